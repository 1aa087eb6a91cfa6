// canopy-load: scripted camera clients against a canopy-server (see load/load.hpp, --help).
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "load/load.hpp"

namespace {

namespace cl = canopy::load;

int usage_error(const std::string& msg) {
  std::fprintf(stderr, "canopy-load: %s\n", msg.c_str());
  return cl::kExitUsage;
}

cl::ProgressFn progress_line(const cl::Options& o, std::size_t step, std::size_t steps) {
  if (o.quiet || !isatty(STDERR_FILENO)) return {};
  return [step, steps](const cl::Progress& p) {
    std::fprintf(stderr, "\r[%6.1f/%.1f s] step %zu/%zu  connected %d/%d  frames %llu  errors %d   ",
                 p.elapsed_s, p.duration_s, step + 1, steps, p.connected, p.clients,
                 static_cast<unsigned long long>(p.frames), p.errors);
    std::fflush(stderr);
  };
}

int run(const cl::Options& o, const std::vector<canopy::scene::Keyframe>* keys) {
  const std::vector<int> counts = o.sweep.empty() ? std::vector<int>{o.clients} : o.sweep;
  std::vector<cl::StepResult> steps;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const cl::ProgressFn progress = progress_line(o, i, counts.size());
    steps.push_back(cl::run_step(o, counts[i], keys, progress));
    if (progress) std::fprintf(stderr, "\n");
    std::printf("== %d client(s), %.1f s, %s\n%s", counts[i], steps.back().duration_s,
                cl::step_failed(steps.back()) ? "FAILED" : "ok",
                cl::summary_table(steps.back()).c_str());
  }
  std::string error, plot;
  if (!o.sweep.empty()) {
    plot = o.plot.empty() ? cl::default_plot_path(o.report) : o.plot;
    std::printf("== capacity\n%s", cl::capacity_table(steps).c_str());
    if (!canopy::image::write_image(cl::plot_capacity(steps), plot, error)) {
      std::fprintf(stderr, "canopy-load: %s\n", error.c_str());
      return cl::kExitIo;
    }
    std::printf("plot: %s\n", plot.c_str());
  }
  const nlohmann::json report = cl::report_json(o, steps, plot);
  if (!cl::write_json(report, o.report, error)) {
    std::fprintf(stderr, "canopy-load: %s\n", error.c_str());
    return cl::kExitIo;
  }
  std::printf("report: %s\n", o.report.c_str());
  return report["ok"].get<bool>() ? cl::kExitOk : cl::kExitFailure;
}

}  // namespace

int main(int argc, char** argv) {
  const cl::ParseResult parsed = cl::parse_args(std::vector<std::string>(argv + 1, argv + argc));
  if (!parsed.ok()) return usage_error(parsed.error);
  const cl::Options& o = parsed.options;
  if (o.help) {
    std::fputs(cl::help_text().c_str(), stdout);
    return cl::kExitOk;
  }
  std::optional<std::vector<canopy::scene::Keyframe>> keys;
  if (o.path == cl::PathKind::file) {
    canopy::scene::KeyframeResult k = canopy::scene::load_keyframes_file(o.path_file);
    if (!k) {
      std::fprintf(stderr, "canopy-load: --path %s: %s\n", o.path_file.c_str(), k.error.message.c_str());
      return k.error.code == canopy::scene::ErrorCode::io ? cl::kExitIo : cl::kExitUsage;
    }
    keys = std::move(k.keyframes);
  }
  return run(o, keys ? &*keys : nullptr);
}
