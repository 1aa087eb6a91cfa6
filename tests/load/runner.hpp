// The canopy-load client loop: N protocol v1 sessions on one libwebsockets context, driven on
// the calling thread until the step's duration is over, then closed with 1000.
//
// Per session: connect (subprotocol canopy.v1, token in the URL query and hello, --cookie as
// the handshake's Cookie header), hello; after `welcome` settings {target_fps, width, height}
// (narrowed into welcome.limits), a camera message every 1/camera_rate seconds along its
// CameraScript (only the newest unsent camera is kept: a stalled socket never queues a
// backlog); an ack for every binary frame; --verify decodes each JPEG. Counted as errors:
// server `error` messages, unparsable server messages, invalid frame headers, failed
// verification, failed connects and drops (the last two only without --reconnect; with it a
// drop reconnects with exponential backoff, 0.25 s doubling to 5 s).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "app/host_load.hpp"
#include "load/options.hpp"
#include "load/stats.hpp"
#include "scene/paths.hpp"

namespace canopy::load {

struct ClientStats {
  int id = 0;
  std::uint64_t seed = 0;
  double phase = 0.0;
  std::string session;            // from the last welcome
  std::uint64_t frames = 0;       // valid binary frames
  std::uint64_t bytes = 0;        // binary bytes received (header + image)
  std::uint64_t refined_frames = 0;
  std::uint64_t cameras_sent = 0;
  std::uint64_t acks_sent = 0;
  std::uint64_t verified = 0;     // frames decoded and size-checked (--verify)
  std::vector<double> latency_ms; // camera sent -> first frame echoing its seq arrived
  std::map<std::string, int> errors;  // kind -> count (server error codes, "bad_frame", ...)
  std::vector<int> close_codes;   // WebSocket close codes the server sent (1006: lost)
  int connects = 0;               // successful upgrades
  int reconnects = 0;             // connects after the first
  int connect_failures = 0;
  double connected_s = 0.0;       // time with an open socket
  double target_fps = 0.0;        // sent in settings (--fps narrowed into welcome.limits)
  double server_fps = 0.0;        // last `stats`
  double server_latency_ms = 0.0; // last `stats` (server-side p95)
  double server_render_ms = 0.0;  // last `stats`: mean render+readback and encode per frame
  double server_encode_ms = 0.0;
  std::string last_error;         // one line, for the summary
  int error_count() const;
};

struct StepResult {
  int clients = 0;
  double duration_s = 0.0;  // measured wall time of the step
  std::vector<ClientStats> per_client;
  // The machine canopy-load ran on, over the step ("other": a server on the same machine, and
  // anything else); empty where /proc/stat is missing.
  std::optional<app::HostLoad> host;
};

struct Totals {
  std::uint64_t frames = 0, bytes = 0, cameras = 0;
  double fps = 0.0;          // all clients' frames / duration
  double bytes_per_s = 0.0;
  Summary latency;           // over every client's samples
  int errors = 0, reconnects = 0, clients_with_frames = 0, clients_with_errors = 0;
};
Totals totals(const StepResult& step);
// Any client with an error, or with no frames at all.
bool step_failed(const StepResult& step);

struct Progress {
  double elapsed_s = 0.0, duration_s = 0.0;
  int clients = 0, connected = 0, errors = 0;
  std::uint64_t frames = 0;
};
using ProgressFn = std::function<void(const Progress&)>;

// keyframes: the parsed --path file (PathKind::file), else ignored. progress: about 2 Hz, may
// be empty. Never throws on network trouble: everything ends up in the result.
StepResult run_step(const Options& options, int clients,
                    const std::vector<scene::Keyframe>* keyframes, const ProgressFn& progress);

// "ws path" plus ?token=... / &token=... (percent-encoded) when token is not empty.
std::string path_with_token(const std::string& path, const std::string& token);

}  // namespace canopy::load
