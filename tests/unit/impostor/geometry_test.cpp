#include "impostor/geometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace canopy::impostor {
namespace {

TEST(ImpostorGeometry, BoundingC) {
  // r = 3, h = 8: c = sqrt(3^2 + 4^2) = 5.
  EXPECT_FLOAT_EQ(bounding_c({{0, 0, 0}, 3.0f, 8.0f}), 5.0f);
  EXPECT_FLOAT_EQ(bounding_c({{0, 0, 0}, -1.0f, NAN}), 0.0f);
}

TEST(ImpostorGeometry, InsideCylinderIncludesTheSurface) {
  const Cylinder cyl{{10, 4, 0}, 2.0f, 8.0f};  // y in [0, 8]
  EXPECT_TRUE(inside_cylinder(cyl, {10, 4, 0}));
  EXPECT_TRUE(inside_cylinder(cyl, {12, 4, 0}));  // on the side
  EXPECT_TRUE(inside_cylinder(cyl, {10, 8, 0}));  // on the top
  EXPECT_FALSE(inside_cylinder(cyl, {12.01f, 4, 0}));
  EXPECT_FALSE(inside_cylinder(cyl, {10, 8.01f, 0}));
}

TEST(ImpostorGeometry, SafeAcosIsAccurateAndClamped) {
  for (int i = -1000; i <= 1000; ++i) {
    const float x = static_cast<float>(i) / 1000.0f;
    ASSERT_NEAR(safe_acos(x), std::acos(x), 2e-6f) << x;
  }
  EXPECT_FLOAT_EQ(safe_acos(1.0000001f), 0.0f);
  EXPECT_NEAR(safe_acos(-1.5f), 3.14159265f, 1e-6f);
  EXPECT_TRUE(std::isfinite(safe_acos(NAN)));
}

TEST(ImpostorGeometry, WorldToModelFollowsTheYawConvention) {
  // Yaw +90 turns model -Z (forward) to world -X; the inverse takes world -X back to -Z.
  const glm::vec3 w = model_to_world({0, 0, -1}, 90.0f);
  EXPECT_NEAR(w.x, -1.0f, 1e-6f);
  EXPECT_NEAR(w.z, 0.0f, 1e-6f);
  const glm::vec3 m = world_to_model({-1, 0, 0}, 90.0f);
  EXPECT_NEAR(m.z, -1.0f, 1e-6f);
  EXPECT_NEAR(m.x, 0.0f, 1e-6f);
}

TEST(ImpostorGeometry, FrameIsOrthonormalAndFovDerived) {
  Camera c;
  c.forward = {0, -1, -1};  // pitched down 45 degrees
  c.vfov_deg = 90.0f;
  c.width_px = 800;
  c.height_px = 400;  // aspect 2: tan(hfov/2) = 2*tan(45) = 2
  const CameraFrame f = make_frame(c);
  EXPECT_NEAR(glm::dot(f.vf, f.vu), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(f.vr), 1.0f, 1e-6f);
  EXPECT_NEAR(f.tan_half_h, 2.0f, 1e-5f);
  EXPECT_NEAR(f.hfov, 2.0f * std::atan(2.0f), 1e-5f);
  c.forward = {0, 1, 0};  // straight up: parallel to up, still a valid frame
  const CameraFrame g = make_frame(c);
  EXPECT_NEAR(glm::dot(g.vf, g.vu), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::length(g.vu), 1.0f, 1e-6f);
}

TEST(ImpostorGeometry, AngleAtLeastIsTheAngleTestWithItsTolerance) {
  const AngleAtLeast at18(glm::radians(18.0f));
  const auto yawed = [](float deg) {
    return glm::vec3(std::sin(glm::radians(deg)), 0.0f, std::cos(glm::radians(deg)));
  };
  const glm::vec3 z{0.0f, 0.0f, 1.0f};
  EXPECT_TRUE(at18(z, yawed(18.0f))) << "exactly at the angle (rounding aside)";
  EXPECT_TRUE(at18(z, yawed(18.01f)));
  EXPECT_TRUE(at18(z, yawed(180.0f)));
  EXPECT_FALSE(at18(z, yawed(17.99f)));
  EXPECT_FALSE(at18(z, z));
  EXPECT_NEAR(at18.radians(), glm::radians(18.0f), 1e-6f);
  // Decided by the dot far from the angle, by the acos near it: the same answer as the acos.
  for (int i = 0; i <= 3600; ++i) {
    const float deg = 0.05f * static_cast<float>(i);
    ASSERT_EQ(at18(z, yawed(deg)), angle_between(z, yawed(deg)) >= at18.radians()) << deg;
  }
}

}  // namespace
}  // namespace canopy::impostor
