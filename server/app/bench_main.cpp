// canopy-bench: drives a camera path offscreen and writes the benchmark report (DESIGN.md).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/cli.hpp"
#include "app/host_load.hpp"
#include "engine/engine.hpp"
#include "gl/context.hpp"
#include "gl/readback.hpp"
#include "image/image.hpp"
#include "impostor/importance.hpp"

namespace {

using namespace canopy;
using Clock = std::chrono::steady_clock;
constexpr std::uint32_t kJitterStream = 0x6a177e5u;  // random01's third input for --camera-jitter

constexpr const char* kUsage =
    R"(usage: canopy-bench --scene FILE --mode true|impostor --report FILE.json [options]

Drives a camera path over the scene offscreen (headless EGL) and writes a JSON report.
  --scene FILE            scene file (server/scenes/*.json)
  --mode true|impostor    true geometry for every tree, or the GREMM impostor engine
  --report FILE.json      where the report goes (written atomically)
  --target-fps F          frame-rate target the planner budgets for (default 20)
  --duration S            seconds of the path to run, tied to the clock (default 60)
  --fixed-dt S            advance the path by S seconds per frame instead of the clock
  --width W --height H    frame size (default 800x600)
  --path NAME|FILE        flythrough (default), orbit, or a keyframe JSON file
  --seed N                path seed (default: the scene's seed)
  --planner NAME          gremm (default), threshold (Schaufler 1995), roundrobin
  --camera-rate HZ        the camera as a streaming client sends it: sampled from the path
                          HZ times a second, each frame drawn from the newest sample that
                          has reached it and planned with that sample's time (the server's
                          case: frames see one new camera, or two, or none; default 0: each
                          frame at its own time)
  --camera-jitter MS      with --camera-rate: each sample reaches the frames 0 to MS late
                          (uniform, fixed by --seed), as over a network (default 0)
  --reference-every N     every Nth frame also drawn as true geometry and compared (PSNR)
  --reference-shift PX    each reference also drawn true with the camera turned PX pixels
                          right and down, and compared with it: the PSNR of two correct
                          renderings a sub-pixel apart, a yardstick for impostors, which
                          never put their samples where the true ones fall (default
                          0.25; 0 = off)
  --frames DIR            save frames (and reference/diff images) as PNG into DIR
  --frame-log FILE.csv    one CSV row per frame: time, plan/bake/draw parts, bakes, trees,
                          the plan's budget, carry and estimates, its fallbacks, forced
                          bakes, cross-fades, stale impostors (shown at the failure
                          angle or past it), whether it was drawn all true, the scene
                          quality's worst object and weighted mean, and the PSNR
                          of the frames compared (for finding slow or wrong frames; the
                          measured parts are exact only where timed=1)
  --gl auto|device|surfaceless   EGL platform (default auto)
  --quiet                 no progress line
  --help                  this text
The report's "host" says how the machine's CPU was shared during the run (this process, other
processes, idle, and steal: time a hypervisor gave other guests); a busy host is noted on stderr.
Exit codes: 0 ok, 1 runtime failure, 2 bad usage, 3 file error.)";

struct Options {
  std::string scene, report, path = "flythrough", frames_dir, frame_log, planner = "gremm";
  engine::Mode mode = engine::Mode::Impostor;
  double target_fps = 20, duration = 60, fixed_dt = 0, reference_shift = 0.25;
  double camera_rate = 0, camera_jitter_ms = 0;
  long long width = 800, height = 600, reference_every = 0, seed = -1;
  gl::Platform platform = gl::Platform::Auto;
  bool quiet = false;
};

int parse(int argc, char** argv, Options& o) {
  app::Args a({"scene", "mode", "report", "target-fps", "duration", "fixed-dt", "width", "height",
               "path", "seed", "planner", "reference-every", "reference-shift", "frames",
               "frame-log", "gl", "camera-rate", "camera-jitter"},
              {"help", "quiet"});
  if (!a.parse(argc, argv)) return std::fprintf(stderr, "canopy-bench: %s\n", a.error().c_str()), 2;
  if (a.has("help")) return std::puts(kUsage), -1;
  o.scene = a.str("scene", "");
  o.report = a.str("report", "");
  if (o.scene.empty() || o.report.empty())
    return std::fprintf(stderr, "canopy-bench: --scene and --report are required (try --help)\n"), 2;
  const std::string mode = a.str("mode", "impostor");
  if (mode == "true") o.mode = engine::Mode::True;
  else if (mode != "impostor")
    return std::fprintf(stderr, "canopy-bench: --mode must be true or impostor, not '%s'\n", mode.c_str()), 2;
  o.path = a.str("path", o.path);
  o.frames_dir = a.str("frames", "");
  o.frame_log = a.str("frame-log", "");
  o.planner = a.str("planner", o.planner);
  if (o.planner != "gremm" && o.planner != "threshold" && o.planner != "roundrobin")
    return std::fprintf(stderr, "canopy-bench: --planner must be gremm, threshold or roundrobin\n"), 2;
  if (!gl::parse_platform(a.str("gl", "auto"), o.platform))
    return std::fprintf(stderr, "canopy-bench: --gl must be auto, device or surfaceless\n"), 2;
  o.quiet = a.has("quiet");
  if (!a.number("target-fps", 0.5, 1000, o.target_fps) ||
      !a.number("duration", 0.01, 86400, o.duration) ||
      !a.number("fixed-dt", 1e-4, 10, o.fixed_dt) || !a.integer("width", 16, 4096, o.width) ||
      !a.integer("height", 16, 4096, o.height) ||
      !a.integer("reference-every", 0, 1000000, o.reference_every) ||
      !a.number("reference-shift", 0, 4, o.reference_shift) ||
      !a.integer("seed", 0, (1ll << 53), o.seed) ||
      !a.number("camera-rate", 0, 1000, o.camera_rate) ||
      !a.number("camera-jitter", 0, 10000, o.camera_jitter_ms))
    return std::fprintf(stderr, "canopy-bench: %s\n", a.error().c_str()), 2;
  if (o.camera_jitter_ms > 0 && !(o.camera_rate > 0))
    return std::fprintf(stderr, "canopy-bench: --camera-jitter needs --camera-rate\n"), 2;
  return 0;
}

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

double mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double idx = p * double(v.size() - 1);
  const size_t lo = size_t(std::floor(idx)), hi = size_t(std::ceil(idx));
  return v[lo] + (v[hi] - v[lo]) * (idx - double(lo));
}

bool write_json_atomic(const std::string& path, const nlohmann::json& j, std::string& err) {
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream f(tmp);
    if (!f) return err = "cannot write " + path, false;
    f << j.dump(2) << "\n";
    if (!f) return err = "cannot write " + path, false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return err = "cannot rename into " + path + ": " + ec.message(), false;
  return true;
}

bool save_png(const image::Image& img, const std::string& dir, const char* kind, long long frame) {
  char name[64];
  std::snprintf(name, sizeof name, "/%s-%06lld.png", kind, frame);
  std::string err;
  if (!image::write_image(img, dir + name, err)) {
    std::fprintf(stderr, "canopy-bench: %s\n", err.c_str());
    return false;
  }
  return true;
}

// --camera-rate: the newest of the path's samples (at i / rate seconds, sample i reaching the
// frames jitter * u_i later, u_i uniform in [0, 1) from the seed) that has reached a frame at
// t_s; sample 0 (the start) if none has. Returns the sample's index.
long long newest_sample(const Options& o, std::uint64_t seed, double t_s) {
  const double jitter_s = o.camera_jitter_ms / 1000.0;
  const auto arrival = [&](long long i) {
    return double(i) / o.camera_rate +
           jitter_s * double(impostor::random01(seed, std::uint64_t(i), kJitterStream));
  };
  long long i = (long long)std::floor(t_s * o.camera_rate);
  while (i > 0 && arrival(i) > t_s) --i;
  return i;
}

int run(const Options& o) {
  std::string err;
  auto forest = engine::Forest::load(o.scene, err);
  if (!forest) return std::fprintf(stderr, "canopy-bench: %s\n", err.c_str()), 3;
  impostor::Config cfg;
  if (forest->spec().impostors.is_object() &&
      impostor::load_config(forest->spec().impostors, cfg, err) != impostor::ConfigError::none)
    return std::fprintf(stderr, "canopy-bench: %s: impostors: %s\n", o.scene.c_str(), err.c_str()), 2;
  cfg.planner = o.planner == "threshold" ? impostor::PlannerKind::threshold
              : o.planner == "roundrobin" ? impostor::PlannerKind::roundrobin
                                          : impostor::PlannerKind::gremm;
  const uint64_t seed = o.seed >= 0 ? uint64_t(o.seed) : forest->spec().seed;
  auto path = scene::make_path(o.path, forest->layout(), seed);
  if (!path) return std::fprintf(stderr, "canopy-bench: --path: %s\n", path.error.message.c_str()), 2;
  if (!o.frames_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.frames_dir, ec);
    if (ec) return std::fprintf(stderr, "canopy-bench: --frames: %s\n", ec.message().c_str()), 3;
  }
  std::ofstream frame_log;
  const auto frame_log_error = [&] {
    std::fprintf(stderr, "canopy-bench: --frame-log: cannot write %s\n", o.frame_log.c_str());
    return 3;
  };
  if (!o.frame_log.empty()) {
    frame_log.open(o.frame_log);
    if (!frame_log) return frame_log_error();
    frame_log
        << "frame,t_s,frame_ms,timed,plan_ms,bake_ms,bakes,true_ms,quads_ms,draw_ms,"
           "critical,true_trees,impostors,scene_quality,triangles,budget_ms,carry_in_ms,"
           "free_ms,est_draw_ms,est_bake_ms,planned_ms,spare_true,fallbacks,forced_bakes,fades,"
           "fades_from_true,stale,all_true,quality_min,quality_mean,psnr_db\n";
  }

  gl::ContextOptions copts;
  copts.platform = o.platform;
  auto ctx = gl::Context::create(copts);
  if (!ctx) return std::fprintf(stderr, "canopy-bench: %s\n", ctx.error().c_str()), 1;
  std::fprintf(stderr, "canopy-bench: %s\n", ctx->describe().c_str());
  engine::Engine eng(*forest);
  if (!eng.init(cfg, err)) return std::fprintf(stderr, "canopy-bench: %s\n", err.c_str()), 1;
  engine::View view = eng.make_view();
  engine::View ref_view = eng.make_view();
  const float fail_cos = std::cos(glm::radians(view.planner().config().failure_angle_deg));
  const int w = int(o.width), h = int(o.height);
  gl::Framebuffer fb(w, h), ref_fb(w, h);
  gl::Readback readback;
  image::Image frame_img, ref_img, shifted_img;
  const bool tty = !o.quiet && isatty(STDERR_FILENO);

  std::vector<double> frame_ms, psnr, psnr_box4, ref_ms, shifted_psnr, shifted_box4;
  // After warm-up: the frames from the first quarter of the run on (at most 2 s), without the
  // start-up (shader compiles, the atlas allocated, the first impostors baked), which weighs
  // on the mean of a short run; the rate a viewer sees once the scene is up.
  const double warmup_s = std::min(2.0, 0.25 * o.duration);
  double steady_ms = 0;
  long long steady_frames = 0;
  double excluded_ms = 0, last_frame_ms = 0;  // time spent on references/saving: off the clock
  long long frames = 0, timed_frames = 0;
  long long floor_bound = 0;  // frames whose planned draws exceed the budget (floor_bound_fraction)
  size_t true_objects = 0, impostor_objects = 0;
  double sum_terrain = 0, sum_true = 0, sum_quads = 0, sum_tris = 0, sum_plan = 0, sum_bake = 0,
         sum_draw = 0, sum_bakes = 0, sum_critical = 0, sum_clusters = 0;
  long long last_sample = -1, new_samples = 0;  // --camera-rate: frames with a new sample ...
  double sum_sample_age_ms = 0;                 // ... and how old their samples were
  const app::HostSample host_before = app::sample_host();
  const Clock::time_point start = Clock::now();
  for (;;) {
    const double t_s = o.fixed_dt > 0 ? double(frames) * o.fixed_dt
                                      : (ms_since(start) - excluded_ms) / 1000.0;
    if (t_s >= o.duration) break;
    const Clock::time_point frame_start = Clock::now();
    double excluded_this = 0;
    engine::FrameRequest req{path.path->at(t_s),   o.mode,
                             float(o.target_fps),  ms_since(start) - excluded_ms,
                             float(last_frame_ms), {}};
    if (o.camera_rate > 0) {
      const long long i = newest_sample(o, seed, t_s);
      const double sample_s = double(i) / o.camera_rate;
      req.camera = path.path->at(sample_s);
      req.camera_ms = sample_s * 1000.0;  // the client's time of it, as the server passes `t`
      new_samples += i != last_sample;
      last_sample = i;
      sum_sample_age_ms += (t_s - sample_s) * 1000.0;
    }
    const engine::FrameStats s = eng.render(view, req, fb);
    true_objects += s.true_draws;
    sum_tris += double(s.triangles);
    sum_terrain += double(s.terrain_triangles);
    if (s.timed) {  // the GL parts are exact only in timed frames (see FrameStats::timed)
      ++timed_frames;
      sum_true += s.true_ms;
      sum_quads += s.quads_ms;
      sum_plan += s.plan_ms;
      sum_bake += s.bake_ms;
      sum_draw += s.draw_ms;
    }
    floor_bound += s.floor_bound;
    sum_bakes += s.bakes;
    sum_critical += s.critical;
    sum_clusters += s.clusters;
    impostor_objects += s.impostors;
    if (readback.pending() == 2) readback.finish(frame_img);
    readback.start(fb);
    const bool reference = o.reference_every > 0 && frames % o.reference_every == 0;
    double frame_psnr = std::nan("");  // this frame against its reference, when it has one
    if (reference || !o.frames_dir.empty()) {
      const Clock::time_point ex = Clock::now();
      gl::Readback::read_now(fb, frame_img);
      if (!o.frames_dir.empty()) save_png(frame_img, o.frames_dir, "frame", frames);
      if (reference) {
        engine::FrameRequest rr = req;
        rr.mode = engine::Mode::True;
        const Clock::time_point rt = Clock::now();
        eng.render(ref_view, rr, ref_fb);
        gl::Readback::read_now(ref_fb, ref_img);
        ref_ms.push_back(ms_since(rt));
        // Each frame against the reference, whole and over 4x4 blocks (the reference's blocks
        // made once).
        const image::Image ref_box4 = image::box_downsample(ref_img, 4);
        const auto compare_both = [&](const image::Image& img, std::vector<double>& plain,
                                      std::vector<double>& box4) {
          plain.push_back(image::compare(img, ref_img).psnr_db);
          box4.push_back(image::compare(image::box_downsample(img, 4), ref_box4).psnr_db);
        };
        if (o.reference_shift > 0) {  // the same truth, a sub-pixel off: a yardstick
          engine::FrameRequest sr = rr;
          const float px = float(o.reference_shift);
          sr.camera = scene::turned_by_pixels(rr.camera, px, px, h);
          eng.render(ref_view, sr, ref_fb);
          gl::Readback::read_now(ref_fb, shifted_img);
          compare_both(shifted_img, shifted_psnr, shifted_box4);
        }
        compare_both(frame_img, psnr, psnr_box4);
        frame_psnr = psnr.back();
        if (!o.frames_dir.empty()) {
          save_png(ref_img, o.frames_dir, "reference", frames);
          save_png(image::diff_image(frame_img, ref_img), o.frames_dir, "diff", frames);
        }
      }
      excluded_this = ms_since(ex);
      excluded_ms += excluded_this;
    }
    ++frames;
    last_frame_ms = ms_since(frame_start) - excluded_this;  // render + readback of this frame
    frame_ms.push_back(last_frame_ms);
    if (t_s >= warmup_s) {
      steady_ms += last_frame_ms;
      ++steady_frames;
    }
    if (frame_log.is_open()) {
      // The plan's side (empty in true mode): what it allotted and expected, against the
      // measured parts before it, so a slow frame shows whether the estimates or the floors
      // were off.
      static const impostor::FramePlan kNoPlan{};
      const impostor::FramePlan& p =
          o.mode == engine::Mode::Impostor ? view.planner().last_plan() : kNoPlan;
      // Cross-fades in progress: both representations are drawn, a true one at its full cost.
      // Stale: impostors shown at or past the failure angle (a failure once it lasts a frame).
      unsigned fades = 0, fades_from_true = 0, stale = 0;
      for (const impostor::DrawItem& d : p.draws) {
        if (d.current.kind == impostor::Kind::impostor &&
            glm::dot(d.view_dir_model, d.render_dir_model) <= fail_cos)
          ++stale;
        if (d.previous.kind == impostor::Kind::none) continue;
        ++fades;
        if (d.previous.kind == impostor::Kind::true_geometry) ++fades_from_true;
      }
      char row[448];
      std::snprintf(row, sizeof row,
                    "%lld,%.4f,%.3f,%d,%.3f,%.3f,%u,%.3f,%.3f,%.3f,%u,%u,%u,%.4f,%zu,"
                    "%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%u,%u,%u,%u,%u,%u,%d,%.4f,%.4f,",
                    frames - 1, t_s, last_frame_ms, s.timed ? 1 : 0, s.plan_ms, s.bake_ms, s.bakes,
                    s.true_ms, s.quads_ms, s.draw_ms, s.critical, s.true_draws, s.impostors,
                    double(s.scene_quality), s.triangles, double(p.budget_ms),
                    double(p.carry_in_ms), double(p.free_ms), double(p.est_draw_ms),
                    double(p.est_bake_ms), double(p.planned_ms), p.spare_true, p.fallbacks,
                    p.forced_bakes, fades, fades_from_true, stale, p.all_true ? 1 : 0,
                    double(p.quality_min), double(p.quality_mean));
      frame_log << row;
      if (std::isfinite(frame_psnr)) frame_log << frame_psnr;
      frame_log << '\n';
    }
    if (tty && frames % 5 == 0)
      std::fprintf(stderr, "\r[bench %s] %5.1f/%.0f s  frames %lld  fps %5.1f   ", engine::mode_name(o.mode),
                   t_s, o.duration, frames, 1000.0 / std::max(1e-3, frame_ms.back()));
  }
  while (readback.finish(frame_img)) {}
  if (tty) std::fputc('\n', stderr);
  const std::optional<app::HostLoad> host = app::host_load(host_before, app::sample_host());

  const double total_s = std::accumulate(frame_ms.begin(), frame_ms.end(), 0.0) / 1000.0;
  const impostor::MetricsReport m = view.metrics();
  const impostor::CacheStats cs = view.planner().cache().stats();
  const bool imp = o.mode == engine::Mode::Impostor;
  nlohmann::json j;
  j["mode"] = engine::mode_name(o.mode);
  j["planner"] = imp ? nlohmann::json(o.planner) : nlohmann::json(nullptr);
  j["scene"] = o.scene;
  j["renderer"] = ctx->info().renderer;
  j["gl_platform"] = gl::platform_name(ctx->info().platform);
  j["instances"] = forest->instances().size();
  j["models"] = forest->models().size();
  j["triangles_per_model"] = forest->triangles_per_model_mean();
  j["width"] = w;
  j["height"] = h;
  j["target_fps"] = o.target_fps;
  j["duration_s"] = o.fixed_dt > 0 ? double(frames) * o.fixed_dt : o.duration;
  j["wall_s"] = total_s;
  j["fixed_dt"] = o.fixed_dt > 0 ? nlohmann::json(o.fixed_dt) : nlohmann::json(nullptr);
  j["frames"] = frames;
  j["fps"] = {
      {"mean", total_s > 0 ? double(frames) / total_s : 0.0},
      {"median", 1000.0 / std::max(1e-6, percentile(frame_ms, 0.5))},
      {"warmup_s", warmup_s},
      {"after_warmup", steady_ms > 0 ? nlohmann::json(1000.0 * double(steady_frames) / steady_ms)
                                     : nlohmann::json(nullptr)}};
  j["frame_ms"] = {{"p50", percentile(frame_ms, 0.5)}, {"p95", percentile(frame_ms, 0.95)},
                   {"p99", percentile(frame_ms, 0.99)},
                   {"max", frame_ms.empty() ? 0.0 : *std::max_element(frame_ms.begin(), frame_ms.end())}};
  j["true_objects_per_frame"] = frames ? double(true_objects) / double(frames) : 0.0;
  j["impostors_per_frame"] = frames ? double(impostor_objects) / double(frames) : 0.0;
  const double nf = double(std::max(1ll, frames));
  j["triangles_per_frame"] = sum_tris / nf;
  j["terrain_triangles_per_frame"] = sum_terrain / nf;
  j["camera"] = o.camera_rate > 0 ? nlohmann::json{{"rate_hz", o.camera_rate},
                                                   {"jitter_ms", o.camera_jitter_ms},
                                                   {"frames_with_new_sample", new_samples},
                                                   {"sample_age_ms_mean", sum_sample_age_ms / nf}}
                                  : nlohmann::json(nullptr);
  j["triangles_per_second"] = total_s > 0 ? sum_tris / total_s : 0.0;
  const double nt = double(std::max(1ll, timed_frames));
  // Times: means over the timed frames, whose parts are exact (on llvmpipe those frames also
  // pay for the timing; the frame rate above is over all frames). Counts: over all frames.
  j["breakdown_ms"] = {{"timed_frames", timed_frames},
                       {"plan", sum_plan / nt},
                       {"bake", sum_bake / nt},
                       {"draw", sum_draw / nt},
                       {"draw_true", sum_true / nt},
                       {"draw_quads", sum_quads / nt},
                       {"bakes_per_frame", sum_bakes / nf},
                       {"critical_per_frame", sum_critical / nf},
                       {"cluster_impostors_per_frame", sum_clusters / nf}};
  auto or_null = [&](auto v) { return imp ? nlohmann::json(v) : nlohmann::json(nullptr); };
  j["impostors_displayed"] = or_null(m.impostors_displayed);
  j["failures"] = or_null(m.failures);
  j["failure_rate"] = or_null(m.failure_rate);
  j["pops"] = or_null(m.pops);
  // The share of frames whose draws and planning alone exceed the budget (FramePlan::floor_bound).
  j["floor_bound_fraction"] = or_null(frames ? double(floor_bound) / double(frames) : 0.0);
  // The share of frames whose bakes led the camera (FramePlan::leading; GREMM's only).
  j["lead_fraction"] = or_null(m.frames ? double(m.leading_frames) / double(m.frames) : 0.0);
  j["mean_scene_quality"] = or_null(m.mean_scene_quality);
  j["impostor_renders"] = or_null(m.impostor_renders);
  j["cache"] = imp ? nlohmann::json{{"entries", cs.entries}, {"bytes", cs.bytes},
                                    {"budget_bytes", cs.budget_bytes}, {"evictions", cs.evictions},
                                    {"hits", cs.hits}, {"misses", cs.misses},
                                    {"texture_bytes_held", eng.atlas_bytes()},
                                    {"texture_bytes_peak", eng.atlas().peak_bytes()},
                                    {"texture_layers", eng.atlas().layers()},
                                    {"texture_grows", eng.atlas().grows()}}
                   : nlohmann::json(nullptr);
  if (psnr.empty()) {
    j["reference"] = nullptr;
  } else {
    // Exact frames (the whole view drawn true) score the 99 dB cap, so a few of them lift the
    // mean of the dB values by more than any change to the impostors: the median and the count
    // say how the other frames fared.
    const auto exact = std::count_if(psnr.begin(), psnr.end(), [](double v) { return v >= 99.0; });
    j["reference"] = {{"frames_compared", psnr.size()},
                      {"exact_frames", exact},
                      {"psnr_db_mean", mean(psnr)},
                      {"psnr_db_median", percentile(psnr, 0.5)},
                      {"psnr_db_min", *std::min_element(psnr.begin(), psnr.end())},
                      // Both frames averaged over 4x4 blocks first: without the pixel-level
                      // aliasing of one-pixel foliage, which caps the plain PSNR near 20 dB.
                      {"psnr_box4_db_mean", mean(psnr_box4)},
                      {"psnr_box4_db_median", percentile(psnr_box4, 0.5)},
                      {"psnr_box4_db_min", *std::min_element(psnr_box4.begin(), psnr_box4.end())},
                      // The same cameras drawn as true geometry in the same run: a speed ratio
                      // that machine load cannot skew (both sides see the same load).
                      {"true_frame_ms_mean", mean(ref_ms)},
                      {"speedup_vs_true", mean(ref_ms) / std::max(1e-9, mean(frame_ms))}};
    // True geometry against itself turned a sub-pixel (--reference-shift): what two correct
    // renderings of this content score, a yardstick for the PSNR above where impostors make
    // most of the picture (a frame of mostly true trees and terrain, exact, can score higher).
    j["reference"]["shifted_true"] =
        shifted_psnr.empty() ? nlohmann::json(nullptr)
                             : nlohmann::json{{"pixels", o.reference_shift},
                                              {"psnr_db_mean", mean(shifted_psnr)},
                                              {"psnr_box4_db_mean", mean(shifted_box4)}};
  }
  // What else ran: a slow run on a shared host is explained by its load, not guessed at.
  j["host"] = app::host_json<nlohmann::json>(host, std::thread::hardware_concurrency());
  if (frame_log.is_open()) {
    frame_log.close();
    if (!frame_log) return frame_log_error();
  }
  if (!write_json_atomic(o.report, j, err)) return std::fprintf(stderr, "canopy-bench: %s\n", err.c_str()), 3;
  std::fprintf(stderr, "canopy-bench: %s %lld frames, %.2f FPS mean, p95 %.1f ms -> %s\n",
               engine::mode_name(o.mode), frames, j["fps"]["mean"].get<double>(),
               j["frame_ms"]["p95"].get<double>(), o.report.c_str());
  if (host && !app::busy_note(*host).empty())
    std::fprintf(stderr, "canopy-bench: note: %s\n", app::busy_note(*host).c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  app::keep_large_allocations();
  Options o;
  const int rc = parse(argc, argv, o);
  if (rc != 0) return rc < 0 ? 0 : rc;
  return run(o);
}
