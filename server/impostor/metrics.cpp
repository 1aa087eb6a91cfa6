#include "impostor/metrics.hpp"

#include <glm/trigonometric.hpp>

#include "impostor/geometry.hpp"

namespace canopy::impostor {

Metrics::Metrics(const Config& cfg) : at_angle_(glm::radians(cfg.resolved().failure_angle_deg)) {}

FrameMetrics Metrics::observe(const FramePlan& plan) {
  FrameMetrics f;
  ++r_.frames;
  quality_sum_ += static_cast<double>(plan.scene_quality);
  r_.impostor_renders += plan.bakes.size();
  r_.leading_frames += plan.leading ? 1u : 0u;
  for (const DrawItem& d : plan.draws) {
    Seen now;
    now.frame = plan.frame;
    now.impostor = d.current.kind == Kind::impostor;
    now.entry = d.current.entry;
    now.vr = d.render_dir_model;
    now.over = now.impostor && at_angle_(d.view_dir_model, d.render_dir_model);
    if (now.impostor) ++r_.impostors_displayed;
    auto it = seen_.find(d.object);
    if (it != seen_.end()) {
      const Seen& before = it->second;
      const bool consecutive = before.frame + 1 == plan.frame && before.impostor && now.impostor;
      if (consecutive && before.over && now.over) ++f.failures;
      if (consecutive && before.entry != now.entry && at_angle_(before.vr, now.vr)) ++f.pops;
      it->second = now;
    } else {
      seen_.emplace(d.object, now);
    }
  }
  r_.failures += f.failures;
  r_.pops += f.pops;
  r_.failure_rate = r_.impostors_displayed ? static_cast<double>(r_.failures) /
                                                 static_cast<double>(r_.impostors_displayed)
                                           : 0.0;
  r_.mean_scene_quality = quality_sum_ / static_cast<double>(r_.frames);
  return f;
}

MetricsReport Metrics::report() const {
  return r_;
}

}  // namespace canopy::impostor
