#include "impostor/importance.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace canopy::impostor {
namespace {

constexpr float kPi = 3.14159265358979f;

// Camera at the origin looking down -Z, 90 degree vertical FOV, square screen, near 1 m:
// tan(FOV/2) = 1 both ways, horizontal FOV = pi/2.
Camera square_camera() {
  Camera c;
  c.vfov_deg = 90.0f;
  c.width_px = 600;
  c.height_px = 600;
  c.near_m = 1.0f;
  return c;
}

TEST(ImpostorImportance, ApparentSizeEq52) {
  // w=2, h=3, d=10, tan=0.5, cr=1.5: bounds w < 10*0.5 = 5 and h < (10/1.5)*0.5 = 3.333 hold,
  // alpha = h*w*cr / (4 d^2 tan^2) = 3*2*1.5 / (4*100*0.25) = 9/100 = 0.09.
  EXPECT_NEAR(apparent_size(2.0f, 3.0f, 10.0f, 0.5f, 1.5f), 0.09f, 1e-6f);
  // h = 4 >= 3.333: the vertical bound is reached, alpha = 1.
  EXPECT_FLOAT_EQ(apparent_size(2.0f, 4.0f, 10.0f, 0.5f, 1.5f), 1.0f);
  // w = 5 >= 5: the horizontal bound is reached.
  EXPECT_FLOAT_EQ(apparent_size(5.0f, 1.0f, 10.0f, 0.5f, 1.5f), 1.0f);
  // Extremes: d = 1e-6 is inside both bounds -> 1; d = 1e7 -> 9e-14, finite and >= 0.
  EXPECT_FLOAT_EQ(apparent_size(2.0f, 3.0f, 1e-6f, 0.5f, 1.5f), 1.0f);
  const float far = apparent_size(2.0f, 3.0f, 1e7f, 0.5f, 1.5f);
  EXPECT_TRUE(std::isfinite(far));
  EXPECT_GE(far, 0.0f);
  EXPECT_LT(far, 1e-12f);
  EXPECT_FLOAT_EQ(apparent_size(0.0f, 3.0f, 10.0f, 0.5f, 1.5f), 0.0f);
}

TEST(ImpostorImportance, HorizontalAngleEq52) {
  const glm::vec3 vf(0, 0, -1), vu(0, 1, 0);
  // u = (1,1,-1)/sqrt3 projects to (1,0,-1)/sqrt2: acos(1/sqrt2) = pi/4.
  EXPECT_NEAR(horizontal_angle(vf, vu, glm::normalize(glm::vec3(1, 1, -1))), kPi / 4.0f, 1e-6f);
  EXPECT_NEAR(horizontal_angle(vf, vu, glm::vec3(0, 0, -1)), 0.0f, 1e-6f);
  EXPECT_NEAR(horizontal_angle(vf, vu, glm::vec3(0, 0, 1)), kPi, 1e-6f);
  // Straight up: no horizontal part, defined as 0 (no NaN).
  EXPECT_FLOAT_EQ(horizontal_angle(vf, vu, glm::vec3(0, 1, 0)), 0.0f);
}

TEST(ImpostorImportance, ViewImportanceEq52And53) {
  const Config cfg = Config{}.resolved();  // ks=1 kf=0.5 kc=0.5
  const CameraFrame cam = make_frame(square_camera());
  // Centred: d=10, w=2, h=2: alpha = 2*2*1/(4*100*1) = 0.01, dn/d = 0.1, theta=0 -> centring 1.
  // g = (1*0.01 + 0.5*0.1 + 0.5*1) / 2 = 0.56/2 = 0.28.
  EXPECT_NEAR(view_importance(cfg, cam, {{0, 0, -10}, 1.0f, 2.0f}), 0.28f, 1e-6f);
  // Behind the camera: eq 5.3, g = 0.
  EXPECT_FLOAT_EQ(view_importance(cfg, cam, {{0, 0, 10}, 1.0f, 2.0f}), 0.0f);
  // At the horizontal edge (10,0,-10): theta = pi/4 = FOV/2 -> centring 0; d = 14.1421,
  // alpha = 4/(4*200) = 0.005, dn/d = 0.0707107: g = (0.005 + 0.0353553)/2 = 0.0201777.
  EXPECT_NEAR(view_importance(cfg, cam, {{10, 0, -10}, 1.0f, 2.0f}), 0.0201777f, 1e-6f);
}

// view_importance() finds theta from camera-space coordinates instead of calling
// horizontal_angle(); both must give the same g (eq 5.2) for cameras and objects all around.
TEST(ImpostorImportance, ViewImportanceAgreesWithTheEquationsTermByTerm) {
  Config cfg = Config{}.resolved();
  int in_view_count = 0;
  for (int i = 0; i < 2000; ++i) {
    const float a = 0.37f * static_cast<float>(i);
    Camera cam;
    cam.position = {3.0f * std::sin(a), 1.0f + std::cos(1.3f * a), 2.0f * std::cos(0.7f * a)};
    cam.forward = {std::sin(0.11f * a), 0.4f * std::sin(0.23f * a), -std::cos(0.11f * a)};
    cam.up = {0.1f * std::sin(0.05f * a), 1.0f, 0.0f};
    const CameraFrame f = make_frame(cam);
    const Cylinder cyl{
        {20.0f * std::sin(1.7f * a), 5.0f * std::sin(0.9f * a), -20.0f * std::cos(0.6f * a)},
        1.0f + 0.5f * std::sin(a),
        4.0f};
    const float c = bounding_c(cyl);
    float expected = 0.0f;
    if (in_view(f, cyl.centre, c)) {
      ++in_view_count;
      const glm::vec3 to = cyl.centre - f.position;
      const float d = glm::length(to);
      const float alpha = apparent_size(2.0f * cyl.radius, cyl.height, d, f.tan_half_h, f.cr);
      const float front = std::clamp(f.near_m / d, 0.0f, 1.0f);
      const float theta = horizontal_angle(f.vf, f.vu, to / d);
      const float centring = std::clamp((f.hfov - 2.0f * theta) / f.hfov, 0.0f, 1.0f);
      expected = (cfg.ks * alpha + cfg.kf * front + cfg.kc * centring) / (cfg.ks + cfg.kf + cfg.kc);
    }
    EXPECT_NEAR(view_importance(cfg, f, cyl), expected, 2e-5f) << "i=" << i;
  }
  EXPECT_GT(in_view_count, 200);  // the sample covers objects in view, not only culled ones
}

TEST(ImpostorImportance, InViewUsesTheBoundingSphere) {
  const CameraFrame cam = make_frame(square_camera());
  EXPECT_TRUE(in_view(cam, {0, 0, -10}, 1.0f));
  EXPECT_FALSE(in_view(cam, {20, 0, -10}, 1.0f));  // 45 degrees beyond the edge
  // Centre just outside the side plane, sphere reaching in: distance to the plane
  // (x - z)/sqrt2 = (10.5 - 10)/1.414 = 0.354 < c = 1.
  EXPECT_TRUE(in_view(cam, {10.5f, 0, -10}, 1.0f));
  EXPECT_FALSE(in_view(cam, {0, 0, -0.5f}, 0.1f));  // in front of the near plane
}

TEST(ImpostorImportance, SecondaryViewDeadReckonsTranslationAndRotation) {
  Camera prev, now;
  prev.position = {0, 0, 0};
  now.position = {1, 0, 0};
  const float a = glm::radians(10.0f);  // now is turned 10 degrees to the left (toward -X)
  now.forward = {-std::sin(a), 0.0f, -std::cos(a)};
  const Camera s = secondary_view(prev, now, 4.0f);
  // position: now + 4*(now - prev) = (5,0,0); rotation: 10 + 4*10 = 50 degrees.
  EXPECT_NEAR(s.position.x, 5.0f, 1e-5f);
  const float b = glm::radians(50.0f);
  EXPECT_NEAR(s.forward.x, -std::sin(b), 1e-4f);
  EXPECT_NEAR(s.forward.z, -std::cos(b), 1e-4f);
  EXPECT_NEAR(s.up.y, 1.0f, 1e-4f);
  // Zero motion: the secondary view is the current view.
  const Camera z = secondary_view(now, now, 4.0f);
  EXPECT_FLOAT_EQ(z.position.x, now.position.x);
  EXPECT_NEAR(z.forward.x, now.forward.x, 1e-6f);
}

TEST(ImpostorImportance, RandomTermIsSeededAndUniform) {
  EXPECT_FLOAT_EQ(random01(1, 7, 42), random01(1, 7, 42));
  EXPECT_NE(random01(1, 7, 42), random01(2, 7, 42));
  EXPECT_NE(random01(1, 7, 42), random01(1, 8, 42));
  double sum = 0.0;
  for (std::uint32_t i = 0; i < 10000; ++i) {
    const float r = random01(3, 1, i);
    ASSERT_GE(r, 0.0f);
    ASSERT_LT(r, 1.0f);
    sum += static_cast<double>(r);
  }
  EXPECT_NEAR(sum / 10000.0, 0.5, 0.02);
}

TEST(ImpostorImportance, TauEq51) {
  const Config cfg = Config{}.resolved();  // wp=1 ws=0.5 wr=0.05
  // (1*0.28 + 0.5*0.5 + 0.05*0.2) / 1.55 = 0.54/1.55 = 0.3483871
  EXPECT_NEAR(importance(cfg, 0.28f, 0.5f, 0.2f), 0.3483871f, 1e-6f);
  EXPECT_FLOAT_EQ(importance(cfg, 1.0f, 1.0f, 1.0f), 1.0f);
  EXPECT_FLOAT_EQ(importance(cfg, 0.0f, 0.0f, 0.0f), 0.0f);
  EXPECT_FLOAT_EQ(importance(cfg, NAN, 0.0f, 0.0f), 0.0f);
}

TEST(ImpostorImportance, ExtremesStayFiniteAndInRange) {
  const Config cfg = Config{}.resolved();
  for (float fov : {1.0f, 179.0f}) {
    for (float d : {1e-6f, 1e7f}) {
      Camera c = square_camera();
      c.vfov_deg = fov;
      c.width_px = 800;
      c.height_px = 600;
      const CameraFrame f = make_frame(c);
      ASSERT_TRUE(std::isfinite(f.hfov));
      const float g = view_importance(cfg, f, {{0, 0, -d}, 1.0f, 4.0f});
      EXPECT_TRUE(std::isfinite(g)) << fov << " " << d;
      EXPECT_GE(g, 0.0f);
      EXPECT_LE(g, 1.0f);
    }
  }
  // Degenerate camera vectors fall back to defaults.
  Camera bad;
  bad.forward = {0, 0, 0};
  bad.up = {0, 0, 0};
  const CameraFrame f = make_frame(bad);
  EXPECT_NEAR(glm::length(f.vf), 1.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(f.vf, f.vu), 0.0f, 1e-6f);
}

}  // namespace
}  // namespace canopy::impostor
