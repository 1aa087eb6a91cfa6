#include "impostor/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <glm/trigonometric.hpp>
#include <utility>

namespace canopy::impostor {
namespace {

glm::vec3 yawed(float deg) {
  return {std::sin(glm::radians(deg)), 0.0f, std::cos(glm::radians(deg))};
}

DrawItem impostor(std::uint32_t object, EntryId entry, float vo_deg, float vr_deg) {
  DrawItem d;
  d.object = object;
  d.current = {Kind::impostor, 0, entry};
  d.view_dir_model = yawed(vo_deg);
  d.render_dir_model = yawed(vr_deg);
  return d;
}

DrawItem true_draw(std::uint32_t object) {
  DrawItem d;
  d.object = object;
  d.current = {Kind::true_geometry, 0, kNoEntry};
  return d;
}

FramePlan frame(std::uint64_t id, float quality, std::vector<DrawItem> draws, std::size_t bakes = 0,
                bool leading = false) {
  FramePlan p;
  p.frame = id;
  p.leading = leading;
  p.scene_quality = quality;
  p.draws = std::move(draws);
  p.bakes.resize(bakes);
  return p;
}

TEST(ImpostorMetrics, HandMadeSequence) {
  Metrics m;  // 18 degrees
  // object 7: error 0, 20, 25 (failure: two consecutive frames >= 18), then a switch to an
  // impostor rendered 25 degrees away from the old one (pop), a 10 degree switch (no pop), a
  // gap (frame 6 missing), then errors 25 and 25 in frames 7 and 8 (failure).
  // object 9: true, then errors 30 and 30 as an impostor (failure in frame 3 only).
  // Frames 1 and 4 bake, frame 4 ahead of the camera.
  // Each frame's own failures and pops, as observe() returns them.
  const auto counts = [](FrameMetrics f) { return std::pair(f.failures, f.pops); };
  using P = std::pair<std::uint32_t, std::uint32_t>;
  EXPECT_EQ(counts(m.observe(frame(1, 1.0f, {impostor(7, 1, 0, 0), true_draw(9)}, 2))), P(0, 0));
  EXPECT_EQ(counts(m.observe(frame(2, 0.8f, {impostor(7, 1, 20, 0), impostor(9, 5, 30, 0)}))),
            P(0, 0));
  EXPECT_EQ(counts(m.observe(frame(3, 0.6f, {impostor(7, 1, 25, 0), impostor(9, 5, 30, 0)}))),
            P(2, 0));
  EXPECT_EQ(counts(m.observe(frame(4, 0.9f, {impostor(7, 2, 25, 25)}, 1, true))), P(0, 1));
  EXPECT_EQ(counts(m.observe(frame(5, 0.7f, {impostor(7, 3, 30, 35)}))), P(0, 0));
  EXPECT_EQ(counts(m.observe(frame(7, 0.5f, {impostor(7, 3, 60, 35)}))), P(0, 0));
  EXPECT_EQ(counts(m.observe(frame(8, 0.5f, {impostor(7, 3, 60, 35)}))), P(1, 0));
  const MetricsReport r = m.report();
  EXPECT_EQ(r.frames, 7u);
  EXPECT_EQ(r.impostors_displayed, 9u);  // object 7: 7 frames, object 9: 2
  EXPECT_EQ(r.failures, 3u);             // 7 in frames 3 and 8, 9 in frame 3
  EXPECT_NEAR(r.failure_rate, 3.0 / 9.0, 1e-12);
  EXPECT_EQ(r.pops, 1u);  // frame 4 (25 >= 18); frame 5 switched only 10
  EXPECT_NEAR(r.mean_scene_quality, 5.0 / 7.0, 1e-6);  // (1+0.8+0.6+0.9+0.7+0.5+0.5)/7
  EXPECT_EQ(r.impostor_renders, 3u);
  EXPECT_EQ(r.leading_frames, 1u);
}

TEST(ImpostorMetrics, ThresholdIsConfigurableAndEmptyIsClean) {
  Metrics empty;
  EXPECT_EQ(empty.report().failures, 0u);
  EXPECT_DOUBLE_EQ(empty.report().failure_rate, 0.0);
  Config c;
  c.failure_angle_deg = 30.0f;
  Metrics m(c);
  m.observe(frame(1, 1.0f, {impostor(1, 1, 25, 0)}));
  m.observe(frame(2, 1.0f, {impostor(1, 1, 25, 0)}));  // 25 < 30: no failure
  m.observe(frame(3, 1.0f, {impostor(1, 1, 31, 0)}));
  m.observe(frame(4, 1.0f, {impostor(1, 1, 31, 0)}));  // 31 >= 30 twice: failure
  EXPECT_EQ(m.report().failures, 1u);
}

}  // namespace
}  // namespace canopy::impostor
