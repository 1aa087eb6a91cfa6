// impostor/metrics.hpp — the thesis's quality measures (GREMM.md §10), fed one FramePlan per
// frame.
//   impostor failure: an object drawn as an impostor in two consecutive frames with a
//     view-direction error (angle between vo and the impostor's vr) >= failure_angle_deg
//     (18 degrees) in both; failure rate = failures / impostors displayed;
//   pop: an object drawn as impostors in two consecutive frames, switching between two
//     impostors whose render directions differ by >= failure_angle_deg;
//   mean scene quality (eq 5.7 per frame, averaged), impostor renders (bakes), and the frames
//   whose bakes led the camera (not the thesis's: Config::lead_max_ms).
// "Consecutive" means plan.frame values that differ by one. Only `current` representations
// count (a cross-fade's outgoing impostor is not "displayed").
// Does NOT: measure time or images. Thread-safety: one owner.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <unordered_map>

#include "impostor/config.hpp"
#include "impostor/planner.hpp"

namespace canopy::impostor {

struct MetricsReport {
  std::uint64_t frames = 0;
  std::uint64_t impostors_displayed = 0;
  std::uint64_t failures = 0;
  double failure_rate = 0.0;  // failures / impostors_displayed (0 when none displayed)
  std::uint64_t pops = 0;
  double mean_scene_quality = 1.0;
  std::uint64_t impostor_renders = 0;
  std::uint64_t leading_frames = 0;  // frames whose bakes lead the camera (FramePlan::leading)
};

// What one observed frame added to the report's failures and pops.
struct FrameMetrics {
  std::uint32_t failures = 0;
  std::uint32_t pops = 0;
};

class Metrics {
 public:
  explicit Metrics(const Config& cfg = {});
  FrameMetrics observe(const FramePlan& plan);
  [[nodiscard]] MetricsReport report() const;

 private:
  struct Seen {
    std::uint64_t frame = 0;
    bool impostor = false;
    EntryId entry = kNoEntry;
    glm::vec3 vr{0.0f};
    bool over = false;  // error >= angle in that frame
  };
  AngleAtLeast at_angle_;  // failure_angle_deg
  std::unordered_map<std::uint32_t, Seen> seen_;
  MetricsReport r_;
  double quality_sum_ = 0.0;
};

}  // namespace canopy::impostor
