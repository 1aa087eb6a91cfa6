#include "stream/http_util.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <utility>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace canopy::stream {

namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Every '/'-separated segment must be a plain name: no "", ".", "..", hidden or odd characters.
bool safe_segments(std::string_view path) {
  size_t i = 1;
  while (i <= path.size()) {
    const size_t j = std::min(path.find('/', i), path.size());
    const std::string_view seg = path.substr(i, j - i);
    if (!seg.empty() && seg.front() == '.') return false;
    for (char c : seg)
      if (c == '\\' || c == '\0' || static_cast<unsigned char>(c) < 0x20) return false;
    i = j + 1;
  }
  return true;
}

bool inside(const std::filesystem::path& root, const std::filesystem::path& p) {
  auto r = root.begin(), q = p.begin();
  for (; r != root.end(); ++r, ++q)
    if (q == p.end() || *q != *r) return false;
  return true;
}

}  // namespace

bool percent_decode(std::string_view in, std::string& out) {
  out.clear();
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out += in[i];
      continue;
    }
    if (i + 2 >= in.size()) return false;
    const int hi = hex_value(in[i + 1]), lo = hex_value(in[i + 2]);
    if (hi < 0 || lo < 0) return false;
    const char c = static_cast<char>(hi * 16 + lo);
    if (c == '\0') return false;
    out += c;
    i += 2;
  }
  return true;
}

std::string_view mime_type(std::string_view path) {
  const size_t dot = path.rfind('.');
  const std::string_view ext = dot == std::string_view::npos ? "" : path.substr(dot + 1);
  if (ext == "html" || ext == "htm") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "json" || ext == "map") return "application/json";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "ico") return "image/x-icon";
  if (ext == "wasm") return "application/wasm";
  if (ext == "txt" || ext == "md") return "text/plain; charset=utf-8";
  if (ext == "woff2") return "font/woff2";
  return "application/octet-stream";
}

StaticFile resolve_static(const std::string& root, std::string_view uri_path) {
  StaticFile f;
  if (uri_path.empty() || uri_path.front() != '/' || uri_path.size() > 1024) {
    f.status = StaticStatus::bad_request;
    return f;
  }
  std::string decoded;
  if (!percent_decode(uri_path, decoded)) {
    f.status = StaticStatus::bad_request;
    return f;
  }
  // Checked before and after decoding, so neither "/../" nor "/%2e%2e/" gets through.
  if (!safe_segments(uri_path) || !safe_segments(decoded) || decoded.find("//") != std::string::npos) {
    f.status = StaticStatus::forbidden;
    return f;
  }
  if (decoded.back() == '/') decoded += "index.html";
  std::error_code ec;
  const std::filesystem::path canon_root = std::filesystem::weakly_canonical(root, ec);
  if (ec) return f;
  const std::filesystem::path candidate = std::filesystem::path(root) / decoded.substr(1);
  const std::filesystem::path canon = std::filesystem::weakly_canonical(candidate, ec);
  if (ec) return f;
  if (!inside(canon_root, canon)) {
    f.status = StaticStatus::forbidden;
    return f;
  }
  if (!std::filesystem::is_regular_file(canon, ec)) return f;  // not_found
  f.status = StaticStatus::ok;
  f.path = canon.string();
  f.mime = std::string(mime_type(f.path));
  return f;
}

Histogram::Histogram(std::vector<double> bounds) : bounds_(std::move(bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::observe(double v) {
  size_t i = 0;
  while (i < bounds_.size() && v > bounds_[i]) ++i;
  ++counts_[i];
  sum_ += v;
  ++count_;
}

void Histogram::write(std::string& out, const std::string& name, const std::string& help) const {
  out += "# HELP " + name + " " + help + "\n# TYPE " + name + " histogram\n";
  std::uint64_t cum = 0;
  char line[160];
  for (size_t i = 0; i < bounds_.size(); ++i) {
    cum += counts_[i];
    std::snprintf(line, sizeof line, "%s_bucket{le=\"%g\"} %llu\n", name.c_str(), bounds_[i],
                  static_cast<unsigned long long>(cum));
    out += line;
  }
  cum += counts_.back();
  std::snprintf(line, sizeof line, "%s_bucket{le=\"+Inf\"} %llu\n%s_sum %.9g\n%s_count %llu\n", name.c_str(),
                static_cast<unsigned long long>(cum), name.c_str(), sum_, name.c_str(),
                static_cast<unsigned long long>(count_));
  out += line;
}

std::optional<std::uint64_t> heap_in_use_bytes() {
#if defined(__GLIBC__)
  const struct mallinfo2 mi = mallinfo2();  // every arena, and the blocks mmap'd on their own
  return static_cast<std::uint64_t>(mi.uordblks) + static_cast<std::uint64_t>(mi.hblkhd);
#else
  return std::nullopt;
#endif
}

namespace {
std::vector<double> time_buckets() {
  return {0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.033, 0.05, 0.075, 0.1, 0.2, 0.5, 1.0};
}
void counter(std::string& out, const char* name, const char* help, std::uint64_t v, const char* type = "counter") {
  // Appended piece by piece: a long help text is never cut (nor, with it, the value).
  out.append("# HELP ").append(name).append(" ").append(help).append("\n# TYPE ").append(name);
  out.append(" ").append(type).append("\n").append(name).append(" ").append(std::to_string(v));
  out.append("\n");
}
}  // namespace

ServerMetrics::ServerMetrics()
    : frame_(time_buckets()),
      render_(time_buckets()),
      encode_(time_buckets()),
      latency_(time_buckets()),
      plan_(time_buckets()),
      bake_(time_buckets()),
      draw_(time_buckets()),
      readback_(time_buckets()),
      latch_wait_(time_buckets()),
      scene_quality_({0.5, 0.7, 0.8, 0.85, 0.9, 0.95, 0.98, 1.0}) {}

void ServerMetrics::frame_sent(std::size_t bytes, double frame_s, double render_s, double encode_s,
                               double latency_s) {
  std::lock_guard lock(mu_);
  ++frames_sent_;
  bytes_sent_ += bytes;
  frame_.observe(frame_s);
  render_.observe(render_s);
  encode_.observe(encode_s);
  latency_.observe(latency_s);
}

void ServerMetrics::render_parts(const RenderParts& parts) {
  std::lock_guard lock(mu_);
  plan_.observe(parts.plan_s);
  if (parts.bake_s) bake_.observe(*parts.bake_s);
  if (parts.draw_s) draw_.observe(*parts.draw_s);
  readback_.observe(parts.readback_s);
  if (parts.floor_bound) ++floor_bound_;
  if (parts.leading) ++leading_;
  if (parts.scene_quality) scene_quality_.observe(*parts.scene_quality);
  impostors_shown_ += parts.impostors;
  failures_ += parts.failures;
  pops_ += parts.pops;
  if (parts.thread >= 0 && std::size_t(parts.thread) < threads_.size())
    ++threads_[std::size_t(parts.thread)].frames;
}

void ServerMetrics::render_threads(int n) {
  std::lock_guard lock(mu_);
  threads_.assign(std::size_t(std::max(1, n)), ThreadTotals{});
}

void ServerMetrics::frame_dropped() {
  std::lock_guard lock(mu_);
  ++frames_dropped_;
}

void ServerMetrics::session_opened() {
  std::lock_guard lock(mu_);
  ++sessions_total_;
}

void ServerMetrics::session_rejected(std::string_view reason) {
  std::lock_guard lock(mu_);
  if (reason == "server_full") ++rejected_full_;
  else ++rejected_auth_;
}

void ServerMetrics::session_timed_out() {
  std::lock_guard lock(mu_);
  ++timed_out_;
}

void ServerMetrics::nonfinite_camera() {
  std::lock_guard lock(mu_);
  ++nonfinite_;
}

void ServerMetrics::camera_latched() {
  std::lock_guard lock(mu_);
  ++latched_;
}

void ServerMetrics::latch_waited(double seconds) {
  std::lock_guard lock(mu_);
  latch_wait_.observe(seconds);
}

void ServerMetrics::protocol_error() {
  std::lock_guard lock(mu_);
  ++protocol_errors_;
}

void ServerMetrics::cache(int thread, const CacheTotals& totals) {
  std::lock_guard lock(mu_);
  if (thread >= 0 && std::size_t(thread) < threads_.size())
    threads_[std::size_t(thread)].cache = totals;
}

std::string ServerMetrics::prometheus(int sessions, int capacity) const {
  std::lock_guard lock(mu_);
  std::string out;
  counter(out, "canopy_sessions", "Open streaming sessions.", static_cast<std::uint64_t>(sessions), "gauge");
  counter(out, "canopy_sessions_capacity", "max_sessions.", static_cast<std::uint64_t>(capacity), "gauge");
  counter(out, "canopy_sessions_total", "Sessions accepted since start.", sessions_total_);
  counter(out, "canopy_sessions_rejected_full_total", "Connections closed with 1013 (server full).", rejected_full_);
  counter(out, "canopy_sessions_rejected_auth_total", "Connections refused for origin/token.", rejected_auth_);
  counter(out, "canopy_sessions_idle_timeout_total", "Sessions closed with 1008 idle_timeout.", timed_out_);
  counter(out, "canopy_render_nonfinite_camera_total",
          "Poses whose view or projection matrix was not finite (frame skipped; should stay 0).", nonfinite_);
  counter(out, "canopy_render_camera_latched_total",
          "Frames drawn from a camera that arrived while they were planned (late latching).",
          latched_);
  counter(out, "canopy_protocol_errors_total", "Protocol errors detected (replied to or not).", protocol_errors_);
  counter(out, "canopy_frames_sent_total", "Binary frames written to sockets.", frames_sent_);
  counter(out, "canopy_frames_floor_bound_total",
          "Frames rendered whose planned draws alone exceeded the frame budget (the target "
          "frame rate was out of reach there: critical trees and impostors fill the frame).",
          floor_bound_);
  counter(out, "canopy_frames_leading_total",
          "Frames rendered while the camera moved steadily, so that their impostors were baked "
          "ahead of it (impostors.lead_max_ms).",
          leading_);
  counter(out, "canopy_impostors_shown_total",
          "Impostors drawn, summed over the frames rendered (the failure rate's denominator).",
          impostors_shown_);
  counter(out, "canopy_impostor_failures_total",
          "Impostor failures (GREMM.md §10): a tree shown an impostor failure_angle_deg or more "
          "off its view two frames running; failures / shown is the thesis's failure rate.",
          failures_);
  counter(out, "canopy_impostor_pops_total",
          "Impostor pops (GREMM.md §10): a tree switched between impostors rendered "
          "failure_angle_deg or more apart from one frame to the next (cross-faded).",
          pops_);
  out.append(
      "# HELP canopy_render_thread_frames_total Frames rendered (sent or not) by each render "
      "thread (render_threads); sessions are shared out among the threads.\n"
      "# TYPE canopy_render_thread_frames_total counter\n");
  CacheTotals sum;  // over the render threads' caches
  for (std::size_t i = 0; i < threads_.size(); ++i) {
    const CacheTotals& c = threads_[i].cache;
    sum.bytes += c.bytes, sum.entries += c.entries;
    sum.atlas_bytes += c.atlas_bytes, sum.budget_bytes += c.budget_bytes;
    out.append("canopy_render_thread_frames_total{thread=\"")
        .append(std::to_string(i))
        .append("\"} ")
        .append(std::to_string(threads_[i].frames))
        .append("\n");
  }
  counter(out, "canopy_frames_dropped_total", "Frames replaced by a newer one before sending.", frames_dropped_);
  counter(out, "canopy_bytes_sent_total", "Binary frame bytes written.", bytes_sent_);
  counter(out, "canopy_impostor_cache_bytes", "Impostor cache bytes, all views.", sum.bytes,
          "gauge");
  if (const std::optional<std::uint64_t> heap = heap_in_use_bytes())
    counter(out, "canopy_heap_in_use_bytes",
            "Bytes of the process's heap in use (malloc'd and not freed, GL's buffers included): "
            "a leak grows it. RSS also keeps freed blocks (M_TRIM_THRESHOLD), per thread arena.",
            *heap, "gauge");
  counter(out, "canopy_impostor_cache_entries", "Impostor cache entries, all views.", sum.entries,
          "gauge");
  counter(out, "canopy_impostor_texture_bytes",
          "GPU memory the impostor atlas holds (arrays, mips, bake depth).", sum.atlas_bytes,
          "gauge");
  counter(out, "canopy_impostor_budget_bytes",
          "impostors.cache_mb in bytes, times render_threads (a cache each); both totals stay "
          "within it.",
          sum.budget_bytes, "gauge");
  frame_.write(out, "canopy_frame_seconds", "Server time per frame: render + readback + encode.");
  render_.write(out, "canopy_render_seconds", "Render + readback time per frame.");
  encode_.write(out, "canopy_encode_seconds", "JPEG encode time per frame.");
  latency_.write(out, "canopy_latency_seconds", "Camera received -> frame sent.");
  plan_.write(out, "canopy_render_plan_seconds",
              "Part of render: impostor planning (importance, lookup, plan).");
  bake_.write(out, "canopy_render_bake_seconds",
              "Part of render: impostor re-renders (bakes and their mipmaps); timed frames only.");
  draw_.write(out, "canopy_render_draw_seconds",
              "Part of render: drawing the frame (terrain, true trees, impostor quads); timed "
              "frames only.");
  readback_.write(out, "canopy_render_readback_seconds",
                  "Part of render: reading the frame back to memory.");
  latch_wait_.write(out, "canopy_render_latch_wait_seconds",
                    "Part of render: waiting at the late latch for a camera message that was due "
                    "(latch_wait_ms).");
  scene_quality_.write(out, "canopy_render_scene_quality",
                       "Scene quality of impostored frames rendered (GREMM eq 5.7: 1 = as true "
                       "geometry); the mean is _sum / _count.");
  return out;
}

}  // namespace canopy::stream
