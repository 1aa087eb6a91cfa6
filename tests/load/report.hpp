// canopy-load output: the JSON report, the human summary tables and the capacity plot.
// Pure functions over StepResults (write_* do file I/O). Any thread.
//
// Report (one object): tool, url, path, width, height, fps, camera_rate, duration_s, verify,
// reconnect, ok, steps: [{clients, duration_s, ok, totals {frames, fps, bytes, bytes_per_s,
// cameras_sent, latency_ms {count, mean, p50, p95, p99, max}, errors, reconnects,
// clients_with_frames, clients_with_errors}, per_client: [{id, seed, phase, session, frames, fps,
// bytes, bytes_per_s, refined_frames, cameras_sent, acks_sent, verified, latency_ms {...},
// errors {kind: n}, close_codes [..], connects, reconnects, connect_failures, connected_s,
// target_fps, server_fps, server_latency_ms, server_render_ms, server_encode_ms, last_error}]}],
// and with --sweep also capacity:
// [{clients, fps, fps_per_client, p95_ms, p99_ms, errors}] and plot (the PNG path).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "image/image.hpp"
#include "load/options.hpp"
#include "load/runner.hpp"

namespace canopy::load {

nlohmann::json summary_json(const Summary& s);
nlohmann::json client_json(const ClientStats& c, double duration_s);
nlohmann::json step_json(const StepResult& step);
nlohmann::json report_json(const Options& o, const std::vector<StepResult>& steps,
                           const std::string& plot_path = "");

// Per-client table plus a total row.
std::string summary_table(const StepResult& step);
// One row per sweep step: clients, aggregate fps, fps/client, p50/p95/p99 ms, errors.
std::string capacity_table(const std::vector<StepResult>& steps);

// Capacity curve: aggregate FPS (blue, left axis) and p95 latency (orange, right axis) against
// clients; axes with tick marks, small digit labels and titles (FPS, P95 MS, CLIENTS).
// width/height in pixels (>= 160x120).
image::Image plot_capacity(const std::vector<StepResult>& steps, int width = 640, int height = 400);

// Atomic writes; false with error set.
bool write_json(const nlohmann::json& j, const std::string& path, std::string& error);
// "r.json" -> "r-capacity.png"
std::string default_plot_path(const std::string& report_path);

}  // namespace canopy::load
