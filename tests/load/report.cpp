#include "load/report.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>

namespace canopy::load {

namespace {

using json = nlohmann::json;

double round3(double v) { return std::round(v * 1000.0) / 1000.0; }

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::string pad(const std::string& s, std::size_t w) {
  return s.size() >= w ? s : std::string(w - s.size(), ' ') + s;
}

// ---- tiny rasteriser ---------------------------------------------------------------------

struct Rgba {
  std::uint8_t r, g, b, a;
};
constexpr Rgba kWhite{255, 255, 255, 255};
constexpr Rgba kAxis{40, 40, 40, 255};
constexpr Rgba kGrid{225, 225, 225, 255};
constexpr Rgba kFps{31, 119, 180, 255};
constexpr Rgba kLatency{255, 127, 14, 255};

// 3x5 glyphs, rows top to bottom, bit 2 = left column, one per character of kGlyphChars:
// digits, '.', '-', then the capitals the axis titles use.
constexpr std::array<std::array<std::uint8_t, 5>, 23> kGlyphs{{
    {7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
    {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7},
    {0, 0, 0, 0, 2}, {0, 0, 7, 0, 0},
    {7, 4, 4, 4, 7}, {7, 4, 6, 4, 7}, {7, 4, 6, 4, 4}, {7, 2, 2, 2, 7}, {4, 4, 4, 4, 7},
    {5, 7, 5, 5, 5}, {6, 5, 5, 5, 5}, {7, 5, 7, 4, 4}, {7, 4, 7, 1, 7}, {7, 2, 2, 2, 2},
    {5, 5, 5, 5, 7},
}};
constexpr std::string_view kGlyphChars = "0123456789.-CEFILMNPSTU";  // anything else: blank
static_assert(kGlyphChars.size() == kGlyphs.size());

class Canvas {
 public:
  Canvas(int w, int h) : img_(w, h) { fill(0, 0, w, h, kWhite); }
  void dot(int x, int y, Rgba c) {
    if (x < 0 || y < 0 || x >= img_.width || y >= img_.height) return;
    std::uint8_t* p = img_.row(y) + static_cast<std::size_t>(x) * 4;
    p[0] = c.r, p[1] = c.g, p[2] = c.b, p[3] = c.a;
  }
  void fill(int x0, int y0, int x1, int y1, Rgba c) {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) dot(x, y, c);
  }
  // Bresenham, `thick` pixels wide (square pen).
  void line(int x0, int y0, int x1, int y1, Rgba c, int thick = 1) {
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    while (true) {
      fill(x0 - thick / 2, y0 - thick / 2, x0 - thick / 2 + thick, y0 - thick / 2 + thick, c);
      if (x0 == x1 && y0 == y1) break;
      const int e2 = 2 * err;
      if (e2 >= dy) err += dy, x0 += sx;
      if (e2 <= dx) err += dx, y0 += sy;
    }
  }
  // Text of the characters in kGlyphChars, scale 2: each glyph 6x10 pixels plus 2 of spacing.
  void text(int x, int y, const std::string& s, Rgba c) {
    for (char ch : s) {
      const std::size_t g = kGlyphChars.find(ch);
      if (g != std::string_view::npos)
        for (int r = 0; r < 5; ++r)
          for (int col = 0; col < 3; ++col)
            if (kGlyphs[g][static_cast<std::size_t>(r)] & (4 >> col))
              fill(x + 2 * col, y + 2 * r, x + 2 * col + 2, y + 2 * r + 2, c);
      x += 8;
    }
  }
  static int text_width(const std::string& s) { return static_cast<int>(s.size()) * 8 - 2; }
  image::Image take() { return std::move(img_); }

 private:
  image::Image img_;
};

// A "nice" axis maximum (1, 2, 2.5 or 5 times a power of ten) at or above v.
double nice_max(double v) {
  if (!(v > 0.0)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * p >= v) return m * p;
  return 10.0 * p;
}

std::string tick_label(double v) {
  if (std::abs(v - std::round(v)) < 1e-9) return fixed(v, 0);
  return fixed(v, std::abs(v) < 10 ? 1 : 0);
}

struct Frame {
  int left, right, top, bottom;
  double xmin, xmax, ymax_l, ymax_r;
  int px(double x) const {
    const double u = xmax > xmin ? (x - xmin) / (xmax - xmin) : 0.5;
    return left + static_cast<int>(std::lround(u * (right - left)));
  }
  int py(double y, double ymax) const {
    return bottom - static_cast<int>(std::lround(y / ymax * (bottom - top)));
  }
};

const std::string kTitleFps = "FPS", kTitleLatency = "P95 MS", kTitleClients = "CLIENTS";

void draw_axes(Canvas& c, const Frame& f, const std::vector<int>& xs) {
  constexpr int kTicks = 5;
  for (int i = 0; i <= kTicks; ++i) {
    const double fl = f.ymax_l * i / kTicks, fr = f.ymax_r * i / kTicks;
    const int y = f.py(fl, f.ymax_l);
    c.line(f.left, y, f.right, y, kGrid);
    c.line(f.left - 5, y, f.left, y, kFps, 2);
    c.line(f.right, y, f.right + 5, y, kLatency, 2);
    const std::string l = tick_label(fl), r = tick_label(fr);
    c.text(f.left - 8 - Canvas::text_width(l), y - 5, l, kFps);
    c.text(f.right + 8, y - 5, r, kLatency);
  }
  for (int x : xs) {
    const int px = f.px(x);
    c.line(px, f.bottom, px, f.bottom + 5, kAxis, 2);
    const std::string l = std::to_string(x);
    c.text(px - Canvas::text_width(l) / 2, f.bottom + 9, l, kAxis);
  }
  c.line(f.left, f.bottom, f.right, f.bottom, kAxis, 2);
  c.line(f.left, f.top, f.left, f.bottom, kFps, 2);
  c.line(f.right, f.top, f.right, f.bottom, kLatency, 2);
  // Titles: each y axis's above it, in its series' colour; the x axis's below the tick labels.
  c.text(f.left - Canvas::text_width(kTitleFps) / 2, f.top - 16, kTitleFps, kFps);
  c.text(f.right - Canvas::text_width(kTitleLatency) / 2, f.top - 16, kTitleLatency, kLatency);
  c.text((f.left + f.right - Canvas::text_width(kTitleClients)) / 2, f.bottom + 24, kTitleClients,
         kAxis);
}

void draw_series(Canvas& c, const Frame& f, const std::vector<int>& xs,
                 const std::vector<double>& ys, double ymax, Rgba col) {
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const int x = f.px(xs[i]), y = f.py(ys[i], ymax);
    if (i > 0) c.line(f.px(xs[i - 1]), f.py(ys[i - 1], ymax), x, y, col, 3);
    c.fill(x - 4, y - 4, x + 5, y + 5, col);
  }
}

}  // namespace

json summary_json(const Summary& s) {
  return {{"count", s.count}, {"mean", round3(s.mean)}, {"p50", round3(s.p50)},
          {"p95", round3(s.p95)}, {"p99", round3(s.p99)}, {"max", round3(s.max)}};
}

json client_json(const ClientStats& c, double duration_s) {
  const double d = std::max(duration_s, 1e-9);
  json errors = json::object();
  for (const auto& [kind, n] : c.errors) errors[kind] = n;
  return {{"id", c.id},
          {"seed", c.seed},
          {"phase", round3(c.phase)},
          {"session", c.session},
          {"frames", c.frames},
          {"fps", round3(static_cast<double>(c.frames) / d)},
          {"bytes", c.bytes},
          {"bytes_per_s", round3(static_cast<double>(c.bytes) / d)},
          {"refined_frames", c.refined_frames},
          {"cameras_sent", c.cameras_sent},
          {"acks_sent", c.acks_sent},
          {"verified", c.verified},
          {"latency_ms", summary_json(summarize(c.latency_ms))},
          {"errors", errors},
          {"error_count", c.error_count()},
          {"close_codes", c.close_codes},
          {"connects", c.connects},
          {"reconnects", c.reconnects},
          {"connect_failures", c.connect_failures},
          {"connected_s", round3(c.connected_s)},
          {"target_fps", round3(c.target_fps)},
          {"server_fps", round3(c.server_fps)},
          {"server_latency_ms", round3(c.server_latency_ms)},
          {"server_render_ms", round3(c.server_render_ms)},
          {"server_encode_ms", round3(c.server_encode_ms)},
          {"last_error", c.last_error}};
}

json step_json(const StepResult& step) {
  const Totals t = totals(step);
  json clients = json::array();
  for (const ClientStats& c : step.per_client) clients.push_back(client_json(c, step.duration_s));
  return {{"clients", step.clients},
          {"duration_s", round3(step.duration_s)},
          {"ok", !step_failed(step)},
          {"totals",
           {{"frames", t.frames},
            {"fps", round3(t.fps)},
            {"bytes", t.bytes},
            {"bytes_per_s", round3(t.bytes_per_s)},
            {"cameras_sent", t.cameras},
            {"latency_ms", summary_json(t.latency)},
            {"errors", t.errors},
            {"reconnects", t.reconnects},
            {"clients_with_frames", t.clients_with_frames},
            {"clients_with_errors", t.clients_with_errors}}},
          {"host", app::host_json<json>(step.host, std::thread::hardware_concurrency())},
          {"per_client", clients}};
}

json report_json(const Options& o, const std::vector<StepResult>& steps, const std::string& plot_path) {
  json j = {{"tool", "canopy-load"},
            {"url", o.url},
            {"path", o.path == PathKind::file ? o.path_file : to_string(o.path)},
            {"width", o.width},
            {"height", o.height},
            {"fps", o.fps},
            {"camera_rate", o.camera_rate > 0.0 ? o.camera_rate : o.fps},
            {"duration_s", o.duration_s},
            {"verify", o.verify},
            {"reconnect", o.reconnect},
            {"seed", o.seed}};
  bool ok = !steps.empty();
  json arr = json::array();
  for (const StepResult& s : steps) {
    ok = ok && !step_failed(s);
    arr.push_back(step_json(s));
  }
  j["ok"] = ok;
  j["steps"] = arr;
  if (!o.sweep.empty()) {
    json cap = json::array();
    for (const StepResult& s : steps) {
      const Totals t = totals(s);
      cap.push_back({{"clients", s.clients},
                     {"fps", round3(t.fps)},
                     {"fps_per_client", round3(t.fps / std::max(1, s.clients))},
                     {"p95_ms", round3(t.latency.p95)},
                     {"p99_ms", round3(t.latency.p99)},
                     {"errors", t.errors}});
    }
    j["capacity"] = cap;
    j["plot"] = plot_path;
  }
  return j;
}

std::string summary_table(const StepResult& step) {
  std::ostringstream o;
  o << "client  frames     fps   KB/s  p50 ms  p95 ms  p99 ms  max ms  errors  reconn  close\n";
  auto row = [&](const std::string& name, std::uint64_t frames, double fps, double bps,
                 const Summary& l, int errors, int reconn, const std::string& close) {
    o << pad(name, 6) << pad(std::to_string(frames), 8) << pad(fixed(fps, 1), 8)
      << pad(fixed(bps / 1024.0, 0), 7) << pad(fixed(l.p50, 1), 8) << pad(fixed(l.p95, 1), 8)
      << pad(fixed(l.p99, 1), 8) << pad(fixed(l.max, 1), 8) << pad(std::to_string(errors), 8)
      << pad(std::to_string(reconn), 8) << "  " << close << "\n";
  };
  const double d = std::max(step.duration_s, 1e-9);
  for (const ClientStats& c : step.per_client) {
    std::string close;
    for (int code : c.close_codes) close += (close.empty() ? "" : ",") + std::to_string(code);
    row(std::to_string(c.id), c.frames, static_cast<double>(c.frames) / d,
        static_cast<double>(c.bytes) / d, summarize(c.latency_ms), c.error_count(), c.reconnects,
        close.empty() ? "-" : close);
  }
  const Totals t = totals(step);
  row("total", t.frames, t.fps, t.bytes_per_s, t.latency, t.errors, t.reconnects, "");
  for (const ClientStats& c : step.per_client)
    if (!c.last_error.empty()) o << "client " << c.id << ": " << c.last_error << "\n";
  if (const auto& h = step.host)
    o << "host CPU: canopy-load " << fixed(100 * h->own, 0)
      << " %, other processes (a local server) " << fixed(100 * h->other, 0) << " %, idle "
      << fixed(100 * h->idle, 0) << " %, steal " << fixed(100 * h->steal, 0) << " %\n";
  return o.str();
}

std::string capacity_table(const std::vector<StepResult>& steps) {
  std::ostringstream o;
  o << "clients  agg fps  fps/client  p50 ms  p95 ms  p99 ms  errors\n";
  for (const StepResult& s : steps) {
    const Totals t = totals(s);
    o << pad(std::to_string(s.clients), 7) << pad(fixed(t.fps, 1), 9)
      << pad(fixed(t.fps / std::max(1, s.clients), 1), 12) << pad(fixed(t.latency.p50, 1), 8)
      << pad(fixed(t.latency.p95, 1), 8) << pad(fixed(t.latency.p99, 1), 8)
      << pad(std::to_string(t.errors), 8) << "\n";
  }
  return o.str();
}

image::Image plot_capacity(const std::vector<StepResult>& steps, int width, int height) {
  width = std::max(width, 160);
  height = std::max(height, 120);
  Canvas c(width, height);
  std::vector<int> xs;
  std::vector<double> fps, p95;
  for (const StepResult& s : steps) {
    const Totals t = totals(s);
    xs.push_back(s.clients);
    fps.push_back(t.fps);
    p95.push_back(t.latency.p95);
  }
  Frame f{60, width - 60, 24, height - 40, 0.0, 1.0, 1.0, 1.0};
  if (!xs.empty()) {
    f.xmin = *std::min_element(xs.begin(), xs.end());
    f.xmax = *std::max_element(xs.begin(), xs.end());
    f.ymax_l = nice_max(*std::max_element(fps.begin(), fps.end()) * 1.05);
    f.ymax_r = nice_max(*std::max_element(p95.begin(), p95.end()) * 1.05);
  }
  draw_axes(c, f, xs);
  draw_series(c, f, xs, fps, f.ymax_l, kFps);
  draw_series(c, f, xs, p95, f.ymax_r, kLatency);
  return c.take();
}

bool write_json(const json& j, const std::string& path, std::string& error) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return error = "cannot write " + path, false;
    out << j.dump(2) << "\n";
    if (!out.flush()) return error = "cannot write " + path, false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return error = "cannot write " + path + ": " + ec.message(), false;
  return true;
}

std::string default_plot_path(const std::string& report_path) {
  std::string base = report_path;
  if (base.size() > 5 && base.compare(base.size() - 5, 5, ".json") == 0) base.resize(base.size() - 5);
  return base + "-capacity.png";
}

}  // namespace canopy::load
