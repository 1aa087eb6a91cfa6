// stream_measure: one scripted viewer against a running canopy-server; prints a JSON summary
// (frames/s received, render+readback / encode per frame from the frame headers, server-side
// latency camera received -> frame sent). Used for the issue 5 measurements, not a test.
//   stream_measure PORT [--width 800 --height 600 --fps 30 --seconds 10 --mode impostor --quality 80]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/host_load.hpp"
#include "protocol/protocol.hpp"
#include "ws_client.hpp"

namespace {
namespace proto = canopy::protocol;
using Clock = std::chrono::steady_clock;

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size() - 1) + 0.5))];
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}
}  // namespace

namespace {

constexpr const char* kUsage =
    "usage: stream_measure PORT [--width W] [--height H] [--fps F] [--seconds S]\n"
    "                           [--mode impostor|true] [--quality Q] [--still-every T]\n"
    "One scripted viewer against a canopy-server already listening on 127.0.0.1:PORT: a camera\n"
    "orbiting slowly around the spawn point (60 messages/s), every frame acked. After a 2 s\n"
    "warm-up it measures S seconds (default 10) and prints one JSON object: frames/s received,\n"
    "render + readback and encode per frame (from the frame headers), server-side latency\n"
    "(camera received -> frame sent), the server's render breakdown from /metrics, and how\n"
    "this machine's CPU was shared over the measured seconds (host: the server is \"other\").\n"
    "--still-every T: every T seconds the camera holds still for 0.5 s (the server sends its\n"
    "refined still frame); the report then adds `after_still`, the render time and latency of\n"
    "the first moving frame after each still frame (frames/s then counts the pauses too).\n"
    "Defaults: 800x600, 30 FPS target, impostor mode, JPEG quality 80.\n"
    "Exit codes: 0 ok, 1 no server or the session failed, 2 bad usage.\n";

// Strict number parsing: the whole text, finite, inside [lo, hi].
bool parse_number(const std::string& text, double lo, double hi, double& out) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) || v < lo || v > hi)
    return false;
  out = v;
  return true;
}

std::string num_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

int usage_error(const std::string& what) {
  std::fprintf(stderr, "stream_measure: %s\n%s", what.c_str(), kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && (std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0))
    return std::printf("%s", kUsage), 0;
  if (argc < 2) return usage_error("missing PORT");
  double port_d = 0;
  if (!parse_number(argv[1], 1, 65535, port_d) || port_d != std::floor(port_d))
    return usage_error(std::string("PORT must be an integer in 1..65535, got '") + argv[1] + "'");
  const int port = int(port_d);
  int w = 800, h = 600, quality = 80;
  double fps = 30, seconds = 10, still_every = 0;
  std::string mode = "impostor";
  for (int i = 2; i < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--help" || k == "-h") return std::printf("%s", kUsage), 0;
    if (i + 1 >= argc) return usage_error(k + " needs a value");
    const std::string v = argv[i + 1];
    double x = 0;
    const auto num = [&](double lo, double hi) {
      if (parse_number(v, lo, hi, x)) return true;
      usage_error(k + " must be a number in [" + num_text(lo) + ", " + num_text(hi) + "], got '" +
                  v + "'");
      return false;
    };
    if (k == "--width") {
      if (!num(16, 4096)) return 2;
      w = int(x);
    } else if (k == "--height") {
      if (!num(16, 4096)) return 2;
      h = int(x);
    } else if (k == "--fps") {
      if (!num(1, 240)) return 2;
      fps = x;
    } else if (k == "--seconds") {
      if (!num(0.1, 86400)) return 2;
      seconds = x;
    } else if (k == "--still-every") {
      if (!num(1, 3600)) return 2;
      still_every = x;
    } else if (k == "--quality") {
      if (!num(1, 100)) return 2;
      quality = int(x);
    } else if (k == "--mode") {
      if (v != "impostor" && v != "true")
        return usage_error("--mode is impostor or true, got '" + v + "'");
      mode = v;
    } else {
      return usage_error("unknown option '" + k + "'");
    }
  }
  canopy::itest::WsClient ws;
  if (ws.connect(port) != 101)
    return std::fprintf(
               stderr,
               "stream_measure: no canopy-server answered the WebSocket upgrade on port %d\n",
               port),
           1;
  ws.send_text(proto::serialize(proto::ClientMessage{proto::Hello{1, w, h, "", "stream_measure"}}));
  proto::Welcome welcome;
  for (;;) {
    auto m = ws.recv(60000);
    if (m.kind == canopy::itest::WsMessage::none) return std::fprintf(stderr, "stream_measure: no welcome\n"), 1;
    if (m.kind != canopy::itest::WsMessage::text) continue;
    auto r = proto::parse_server_message(m.data);
    if (r.ok() && std::holds_alternative<proto::Welcome>(r.value())) {
      welcome = std::get<proto::Welcome>(r.value());
      break;
    }
  }
  proto::Settings st;
  st.target_fps = fps;
  st.quality = quality;
  st.mode = mode == "true" ? proto::Mode::true_geometry : proto::Mode::impostor;
  ws.send_text(proto::serialize(proto::ClientMessage{st}));

  std::vector<double> render_ms, encode_ms, latency_ms, bytes;
  std::vector<double> after_still_render_ms, after_still_latency_ms;
  bool refined_seen = false;  // a refined frame came; the next moving one is "after still"
  std::vector<nlohmann::json> stats;
  std::uint32_t seq = 0;
  const auto start = Clock::now();
  auto next_cam = start;
  const auto warmup = start + std::chrono::seconds(2);
  std::size_t frames = 0, refined = 0;
  Clock::time_point measure_start{};
  canopy::app::HostSample host_before;
  const proto::CameraPose spawn = welcome.spawn;
  while (Clock::now() - start < std::chrono::duration<double>(seconds + 2)) {
    const auto now = Clock::now();
    if (now >= next_cam) {  // a camera orbiting slowly around the spawn point, 60 messages/s
      next_cam += std::chrono::microseconds(16667);
      // With --still-every, the last 0.5 s of each period sends nothing, and the path's time
      // leaves the pauses out, so the camera moves on from where it stopped.
      double t = std::chrono::duration<double>(now - start).count();
      bool hold = false;
      if (still_every > 0) {
        hold = std::fmod(t, still_every) >= still_every - 0.5;
        t -= 0.5 * std::floor(t / still_every);
      }
      if (!hold) {
        proto::Camera c;
        c.seq = ++seq;
        c.pose = spawn;
        c.pose.pos[0] += 10.0 * std::sin(0.3 * t);
        c.pose.pos[2] -= 3.0 * t;
        c.pose.yaw = proto::normalize_yaw(spawn.yaw + 20.0 * std::sin(0.5 * t));
        ws.send_text(proto::serialize(proto::ClientMessage{c}));
      }
    }
    const int wait = int(std::max<long long>(0, std::chrono::duration_cast<std::chrono::milliseconds>(next_cam - Clock::now()).count()));
    auto m = ws.recv(std::max(1, wait));
    if (m.kind == canopy::itest::WsMessage::close) return std::fprintf(stderr, "stream_measure: closed %d\n", m.close_code), 1;
    if (m.kind == canopy::itest::WsMessage::text) {
      auto r = proto::parse_server_message(m.data);
      if (Clock::now() > warmup && r.ok() && std::holds_alternative<proto::Stats>(r.value())) stats.push_back(nlohmann::json::parse(m.data));
      continue;
    }
    if (m.kind != canopy::itest::WsMessage::binary) continue;
    auto d = proto::decode_frame_header(reinterpret_cast<const std::uint8_t*>(m.data.data()), m.data.size());
    if (!std::holds_alternative<proto::DecodedHeader>(d)) continue;
    const auto& fh = std::get<proto::DecodedHeader>(d).header;
    ws.send_text(proto::serialize(proto::ClientMessage{proto::Ack{fh.frame_id}}));
    if (Clock::now() < warmup) continue;
    if (frames == 0) {
      measure_start = Clock::now();
      host_before = canopy::app::sample_host();
    }
    ++frames;
    const bool is_refined = (fh.flags & proto::kFlagRefined) != 0;
    refined += is_refined ? 1 : 0;
    render_ms.push_back(fh.render_us / 1000.0);
    encode_ms.push_back(fh.encode_us / 1000.0);
    latency_ms.push_back(double(fh.send_us - fh.recv_us) / 1000.0);
    if (is_refined) {
      refined_seen = true;
    } else if (refined_seen) {
      refined_seen = false;
      after_still_render_ms.push_back(render_ms.back());
      after_still_latency_ms.push_back(latency_ms.back());
    }
    bytes.push_back(double(m.data.size()));
  }
  const double secs = std::chrono::duration<double>(Clock::now() - measure_start).count();
  const std::optional<canopy::app::HostLoad> host =
      canopy::app::host_load(host_before, canopy::app::sample_host());  // empty with no frame
  nlohmann::json j;
  j["width"] = w;
  j["height"] = h;
  j["target_fps"] = fps;
  j["mode"] = mode;
  j["quality_moving_and_still"] = quality;
  j["frames"] = frames;
  j["refined_frames"] = refined;
  j["fps_received"] = secs > 0 ? double(frames) / secs : 0.0;
  j["render_readback_ms"] = {{"mean", mean(render_ms)}, {"p50", pct(render_ms, 0.5)}, {"p95", pct(render_ms, 0.95)}};
  j["encode_ms"] = {{"mean", mean(encode_ms)}, {"p50", pct(encode_ms, 0.5)}, {"p95", pct(encode_ms, 0.95)}};
  j["latency_ms"] = {{"mean", mean(latency_ms)}, {"p50", pct(latency_ms, 0.5)}, {"p95", pct(latency_ms, 0.95)}};
  j["frame_kib_mean"] = mean(bytes) / 1024.0;
  if (still_every > 0)
    j["after_still"] = {{"frames", after_still_render_ms.size()},
                        {"render_readback_ms_mean", mean(after_still_render_ms)},
                        {"latency_ms_mean", mean(after_still_latency_ms)}};
  j["camera_messages"] = seq;
  if (!stats.empty()) j["last_stats"] = stats.back();
  // The server's own breakdown of render + readback, mean per frame over its whole run (the
  // warm-up included): canopy_render_*_seconds_{sum,count} from /metrics.
  const auto metrics = canopy::itest::http_request(port, "GET", "/metrics");
  nlohmann::json parts = nlohmann::json::object();
  for (const char* part : {"plan", "bake", "draw", "readback"}) {
    const std::string name = std::string("canopy_render_") + part + "_seconds_";
    double sum = 0, count = 0;
    for (std::size_t at = 0; (at = metrics.body.find(name, at)) != std::string::npos;
         at += name.size()) {
      const std::size_t v = metrics.body.find(' ', at);
      if (metrics.body.compare(at + name.size(), 3, "sum") == 0)
        sum = std::atof(metrics.body.c_str() + v + 1);
      if (metrics.body.compare(at + name.size(), 5, "count") == 0)
        count = std::atof(metrics.body.c_str() + v + 1);
    }
    if (count > 0) parts[part] = 1000.0 * sum / count;
  }
  j["server_render_parts_mean_ms"] = parts;
  // The machine over the measured seconds. "other" is the server (and anything else that ran);
  // steal is CPU time the hypervisor gave to other guests, which slows the server too.
  j["host"] = canopy::app::host_json<nlohmann::json>(host, std::thread::hardware_concurrency());
  if (host && host->steal > canopy::app::kBusySteal)
    std::fprintf(
        stderr,
        "stream_measure: note: the hypervisor took %.0f %% of the CPU (steal) during the run\n",
        100 * host->steal);
  std::printf("%s\n", j.dump(2).c_str());
  return 0;
}
