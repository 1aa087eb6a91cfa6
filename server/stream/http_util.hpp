// canopy::stream HTTP helpers — static-file path resolution, content types, security headers,
// and the Prometheus metrics registry of the server.
//
// USAGE
//   StaticFile f = resolve_static("/srv/client-web", "/js/app.mjs");
//   if (f.status == StaticStatus::ok) serve(f.path, f.mime);   // else 400/403/404
//   ServerMetrics m;  m.frame_sent(bytes, frame_s, render_s, encode_s, latency_s);
//   std::string text = m.prometheus(sessions, capacity);
// resolve_static refuses: a path not starting with '/', longer than 1024 bytes, holding NUL,
// a backslash, a '..' or hidden ('.'-prefixed) segment (also after %-decoding), or resolving
// (symlinks followed) outside the root. "/" and "/dir/" mean index.html.
// DOES NOT
//   Touch sockets or read file contents (the lws layer sends the file).
// THREADING
//   resolve_static/mime_type: pure, any thread. ServerMetrics: every method is thread-safe
//   (one internal mutex); the encoder, render and service threads all report into it.
#pragma once

#include <array>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace canopy::stream {

enum class StaticStatus { ok, bad_request, forbidden, not_found };

struct StaticFile {
  StaticStatus status = StaticStatus::not_found;
  std::string path;  // absolute, canonical, inside the root (status ok)
  std::string mime;
};

StaticFile resolve_static(const std::string& root, std::string_view uri_path);
std::string_view mime_type(std::string_view path);
// Decodes %XX escapes; false on a malformed escape or an encoded NUL.
bool percent_decode(std::string_view in, std::string& out);

// Headers every HTTP response carries (besides Content-Type/Length).
inline constexpr std::string_view kContentSecurityPolicy =
    "default-src 'self'; connect-src 'self' ws: wss:; img-src 'self' blob: data:; "
    "style-src 'self' 'unsafe-inline'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'";
struct HeaderLine {
  const char* name;  // lower case, with the colon, as lws_add_http_header_by_name wants it
  std::string_view value;
};
// The security headers of every response: generated ones and static files alike.
inline constexpr HeaderLine kSecurityHeaders[] = {
    {"x-content-type-options:", "nosniff"},
    {"content-security-policy:", kContentSecurityPolicy},
    {"referrer-policy:", "no-referrer"},
};

// A Prometheus histogram with fixed upper bounds (seconds).
class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds);
  void observe(double v);
  void write(std::string& out, const std::string& name, const std::string& help) const;

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;  // per bucket (not cumulative); last = +Inf
  double sum_ = 0.0;
  std::uint64_t count_ = 0;
};

// The heap's bytes in use (glibc's mallinfo2: every arena, and blocks mmap'd on their own);
// nullopt without glibc. Locks each arena briefly: for /metrics, not per frame.
std::optional<std::uint64_t> heap_in_use_bytes();

class ServerMetrics {
 public:
  ServerMetrics();
  void frame_sent(std::size_t bytes, double frame_s, double render_s, double encode_s, double latency_s);
  void frame_dropped();
  // The parts of one frame's render + readback, in seconds. Bake and draw are exact only in
  // the engine's timed frames (engine::FrameStats::timed): elsewhere they are left empty.
  struct RenderParts {
    double plan_s = 0.0;
    std::optional<double> bake_s, draw_s;
    double readback_s = 0.0;
    bool floor_bound = false;  // the plan's draws alone exceeded the budget
    bool leading = false;      // the plan's bakes lead the camera (impostor::FramePlan::leading)
    std::optional<double> scene_quality = std::nullopt;  // impostored frames: the plan's (eq 5.7)
    // impostored frames: impostors drawn, and GREMM.md §10's failures and pops among them
    std::uint32_t impostors = 0, failures = 0, pops = 0;
    int thread = 0;  // which render thread drew it (0 .. render_threads - 1)
  };
  // Render thread, every frame rendered (sent or not). Empty parts are not observed.
  void render_parts(const RenderParts& parts);
  // How many render threads the server runs (each counts its frames and its cache from 0);
  // default 1.
  void render_threads(int n);
  void session_opened();
  void session_rejected(std::string_view reason);  // full, unauthorized, ...
  void session_timed_out();                        // idle timeout (1008 idle_timeout)
  void nonfinite_camera();                         // render thread: a pose that would give NaN
  void camera_latched();  // render thread: a frame drawn from a camera newer than it planned for
  void latch_waited(double seconds);  // render thread: waited at the latch for a camera due
  void protocol_error();
  // Impostor cache totals of one render thread's cache: bytes the entries use, entries, and the
  // GPU memory its texture atlas holds (arrays, mips, bake depth), all bounded by its budget.
  // /metrics shows the sums over the threads.
  struct CacheTotals {
    std::uint64_t bytes = 0, entries = 0, atlas_bytes = 0, budget_bytes = 0;
  };
  void cache(int thread, const CacheTotals& totals);
  std::string prometheus(int sessions, int capacity) const;

 private:
  mutable std::mutex mu_;
  std::uint64_t frames_sent_ = 0, frames_dropped_ = 0, bytes_sent_ = 0;
  std::uint64_t sessions_total_ = 0, rejected_full_ = 0, rejected_auth_ = 0, protocol_errors_ = 0;
  std::uint64_t timed_out_ = 0, nonfinite_ = 0, latched_ = 0, floor_bound_ = 0, leading_ = 0;
  std::uint64_t impostors_shown_ = 0, failures_ = 0, pops_ = 0;
  struct ThreadTotals {
    std::uint64_t frames = 0;
    CacheTotals cache;
  };
  std::vector<ThreadTotals> threads_ = std::vector<ThreadTotals>(1);  // per render thread
  Histogram frame_, render_, encode_, latency_;
  Histogram plan_, bake_, draw_, readback_, latch_wait_, scene_quality_;
};

}  // namespace canopy::stream
