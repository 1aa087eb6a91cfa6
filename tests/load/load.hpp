// canopy-load: scripted camera clients for load-testing a Canopy server (library canopy_load).
//
// PURPOSE
//   Many WebSocket sessions in one process (one libwebsockets context, one thread), each a
//   well-behaved protocol v1 client: hello, settings (size, target FPS), camera updates at a
//   steady rate along a scripted path, an ack for every frame. It measures, per client and in
//   total: frames and frames/s, camera->frame latency from the echoed seq (p50/p95/p99/max),
//   bytes/s, errors, close codes and reconnects, and how this machine's CPU was shared over
//   each step (app/host_load.hpp); writes a JSON report, a summary table and, for --sweep, a
//   capacity curve (table + PNG).
//
// USAGE
//   canopy-load --url ws://127.0.0.1:8080/ws --clients 8 --duration 30 --report r.json
//   In code:  Options o = parse_args(args).options;  StepResult s = run_step(o, o.clients, ...);
//             nlohmann::json j = report_json(o, {s});
//   Parts:    stats.hpp (percentiles), options.hpp (CLI), script.hpp (camera paths),
//             report.hpp (JSON, tables, PNG plot), runner.hpp (the lws client loop).
//
// DOES NOT
//   Render, judge image quality, or speak TLS (ws:// only; put wss behind a local proxy).
//   Paths run without terrain (the welcome message carries only the scene bounds): the
//   fly-through is flown over flat ground at the lowest point of the bounds.
//
// THREADING
//   run_step() runs the whole lws event loop on the calling thread and returns when done;
//   everything else is pure functions / values usable from any thread.
#pragma once

#include "load/options.hpp"
#include "load/report.hpp"
#include "load/runner.hpp"
#include "load/script.hpp"
#include "load/stats.hpp"
