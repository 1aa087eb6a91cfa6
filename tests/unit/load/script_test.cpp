#include "load/script.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "protocol/protocol.hpp"

namespace cl = canopy::load;
namespace p = canopy::protocol;

namespace {

p::Bounds bounds() {
  p::Bounds b;
  b.min = {-90.0, -4.0, -60.0};
  b.max = {90.0, 25.0, 60.0};
  return b;
}

// The pose must be a valid camera message on the wire.
void expect_valid_on_wire(const p::CameraPose& pose) {
  p::Camera c;
  c.seq = 1;
  c.pose = pose;
  const auto r = p::parse_client_message(p::serialize(p::ClientMessage{c}));
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
}

double distance(const p::CameraPose& a, const p::CameraPose& b) {
  double d = 0;
  for (int i = 0; i < 3; ++i) d += std::pow(a.pos[static_cast<std::size_t>(i)] - b.pos[static_cast<std::size_t>(i)], 2.0);
  return std::sqrt(d);
}

}  // namespace

TEST(Area, FromBoundsAndMinimumSize) {
  const canopy::scene::Area a = cl::area_from_bounds(bounds());
  EXPECT_FLOAT_EQ(a.min.x, -90.0f);
  EXPECT_FLOAT_EQ(a.min.y, -60.0f);  // z
  EXPECT_FLOAT_EQ(a.max.y, 60.0f);
  p::Bounds tiny;  // all zero: grown to 20 m around the centre
  const canopy::scene::Area t = cl::area_from_bounds(tiny);
  EXPECT_FLOAT_EQ(t.size().x, 20.0f);
  EXPECT_FLOAT_EQ(t.size().y, 20.0f);
}

TEST(RandomWalk, DeterministicInsideAreaIncreasingTime) {
  const canopy::scene::Area a = cl::area_from_bounds(bounds());
  const auto k1 = cl::random_walk(a, -4.0f, 42, 60.0);
  const auto k2 = cl::random_walk(a, -4.0f, 42, 60.0);
  const auto k3 = cl::random_walk(a, -4.0f, 43, 60.0);
  ASSERT_EQ(k1.size(), k2.size());
  ASSERT_GE(k1.back().t, 60.0);
  bool differs = false;
  for (std::size_t i = 0; i < k1.size(); ++i) {
    EXPECT_EQ(k1[i].pos, k2[i].pos);
    if (i > 0) {
      EXPECT_GT(k1[i].t, k1[i - 1].t);
    }
    EXPECT_TRUE(a.contains({k1[i].pos.x, k1[i].pos.z}));
    EXPECT_GE(k1[i].pos.y, -4.0f + 2.0f);
    EXPECT_LE(k1[i].pos.y, -4.0f + 10.0f);
    differs = differs || k1[i].pos != k3[i].pos;
  }
  EXPECT_TRUE(differs);
  // Steps of about 8 m (4 m/s, 2 s): it moves.
  const glm::vec3 d = k1[1].pos - k1[0].pos;
  EXPECT_GT(std::hypot(d.x, d.z), 1.0f);
}

TEST(CameraScript, EveryKindGivesValidWireCameras) {
  std::vector<canopy::scene::Keyframe> keys(2);
  keys[1].t = 4.0;
  keys[1].pos = {10.0f, 2.0f, 0.0f};
  for (cl::PathKind kind : {cl::PathKind::flythrough, cl::PathKind::orbit, cl::PathKind::random,
                            cl::PathKind::file}) {
    SCOPED_TRACE(cl::to_string(kind));
    const cl::CameraScript s({kind, &keys, 7, 0.25, 30.0}, bounds());
    for (double t = 0.0; t < 30.0; t += 0.37) expect_valid_on_wire(s.at(t));
    EXPECT_GT(distance(s.at(0.0), s.at(1.5)), 0.1);  // it moves
  }
}

TEST(CameraScript, SeedsGiveDifferentFlythroughs) {
  const cl::CameraScript a({cl::PathKind::flythrough, nullptr, 1, 0.0, 60.0}, bounds());
  const cl::CameraScript b({cl::PathKind::flythrough, nullptr, 1, 0.0, 60.0}, bounds());
  const cl::CameraScript c({cl::PathKind::flythrough, nullptr, 2, 0.0, 60.0}, bounds());
  EXPECT_EQ(a.at(3.0).pos, b.at(3.0).pos);
  EXPECT_GT(distance(a.at(3.0), c.at(3.0)), 0.5);
}

TEST(CameraScript, FlythroughFliesAboveTheLowestGround) {
  const cl::CameraScript s({cl::PathKind::flythrough, nullptr, 5, 0.0, 60.0}, bounds());
  for (double t = 0.0; t < 60.0; t += 1.0) {
    EXPECT_GE(s.at(t).pos[1], -4.0 + 3.0 - 1e-3);
    EXPECT_LE(s.at(t).pos[1], -4.0 + 8.0 + 1e-3);
  }
}

TEST(CameraScript, PhaseShiftsTheOrbit) {
  const cl::CameraScript a({cl::PathKind::orbit, nullptr, 1, 0.0, 60.0}, bounds());
  const cl::CameraScript b({cl::PathKind::orbit, nullptr, 1, 0.5, 60.0}, bounds());
  const double half = 0.5 * a.period();
  EXPECT_LT(distance(b.at(0.0), a.at(half)), 1e-3);
  EXPECT_GT(distance(b.at(0.0), a.at(0.0)), 1.0);
}

TEST(CameraScript, KeyframeFileLoops) {
  std::vector<canopy::scene::Keyframe> keys(3);
  for (int i = 0; i < 3; ++i) {
    keys[static_cast<std::size_t>(i)].t = 2.0 * i;
    keys[static_cast<std::size_t>(i)].pos = {3.0f * static_cast<float>(i), 1.0f, 0.0f};
  }
  const cl::CameraScript s({cl::PathKind::file, &keys, 1, 0.0, 10.0}, bounds());
  EXPECT_DOUBLE_EQ(s.period(), 4.0);
  EXPECT_NEAR(s.at(1.0).pos[0], s.at(5.0).pos[0], 1e-5);
  EXPECT_NEAR(s.at(2.0).pos[0], 3.0, 1e-5);  // passes through the keyframe
}

TEST(ToPose, ClampsIntoProtocolRanges) {
  canopy::scene::Camera c;
  c.pitch = 89.9f;  // as float, a hair above the protocol's 89.9
  c.yaw = 270.0f;
  c.fov = 200.0f;
  c.pos = {2e6f, 0.0f, -2e6f};
  const p::CameraPose pose = cl::to_pose(c);
  EXPECT_LE(pose.pitch, p::kMaxPitch);
  EXPECT_DOUBLE_EQ(pose.yaw, -90.0);
  EXPECT_DOUBLE_EQ(pose.fov, p::kMaxFov);
  EXPECT_DOUBLE_EQ(pose.pos[0], p::kMaxCoord);
  expect_valid_on_wire(pose);
}
