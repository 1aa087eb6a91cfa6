#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <glm/gtc/quaternion.hpp>

#include "scene/camera.hpp"
#include "scene/paths.hpp"
#include "scene/terrain.hpp"

namespace cs = canopy::scene;
using cs::ErrorCode;

namespace {

void expect_vec_near(glm::vec3 a, glm::vec3 b, float tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

// Orientation in double precision: yaw about world +Y, then pitch about the local +X.
glm::dquat orientation(const cs::Camera& c) {
  return glm::angleAxis(glm::radians(double(c.yaw)), glm::dvec3(0, 1, 0)) *
         glm::angleAxis(glm::radians(double(c.pitch)), glm::dvec3(1, 0, 0));
}

double angle_between(const cs::Camera& a, const cs::Camera& b) {
  const glm::dquat r = glm::inverse(orientation(a)) * orientation(b);
  return glm::degrees(2.0 * std::atan2(glm::length(glm::dvec3(r.x, r.y, r.z)), std::abs(r.w)));
}

TEST(Camera, BasisFollowsTheWorldConvention) {
  cs::Camera c;
  expect_vec_near(c.forward(), {0, 0, -1}, 1e-6f);
  expect_vec_near(c.right(), {1, 0, 0}, 1e-6f);
  expect_vec_near(c.up(), {0, 1, 0}, 1e-6f);
  c.yaw = 90.0f;
  expect_vec_near(c.forward(), {-1, 0, 0}, 1e-6f);
  c.pitch = 30.0f;
  EXPECT_NEAR(c.forward().y, 0.5f, 1e-6f);
  EXPECT_NEAR(glm::dot(c.forward(), c.up()), 0.0f, 1e-6f);
  EXPECT_NEAR(glm::dot(c.right(), c.up()), 0.0f, 1e-6f);
  EXPECT_NEAR(c.up().y, std::cos(glm::radians(30.0f)), 1e-6f);
  // The double-precision orientation used by the path tests agrees with forward().
  expect_vec_near(glm::vec3(orientation(c) * glm::dvec3(0, 0, -1)), c.forward(), 1e-6f);
  c.pitch = 200.0f;  // clamped
  EXPECT_NEAR(c.forward().y, std::sin(glm::radians(cs::kMaxPitch)), 1e-5f);
}

TEST(Camera, ViewAndProjectionPutTheLookPointAtScreenCentre) {
  cs::Camera c;
  c.pos = {5, 3, -2};
  c.yaw = 37.0f;
  c.pitch = -12.0f;
  c.fov = 50.0f;
  const glm::vec3 target = c.pos + 10.0f * c.forward();
  const glm::vec4 v = c.view() * glm::vec4(target, 1.0f);
  expect_vec_near(glm::vec3(v), {0, 0, -10}, 1e-4f);
  const glm::vec4 clip = c.projection(4.0f / 3.0f, 0.1f, 100.0f) * v;
  EXPECT_NEAR(clip.x / clip.w, 0.0f, 1e-5f);
  EXPECT_NEAR(clip.y / clip.w, 0.0f, 1e-5f);
  // A point at the top edge of the vertical fov lands at NDC y = 1.
  const glm::vec3 top = c.pos + 10.0f * (c.forward() + std::tan(glm::radians(25.0f)) * c.up());
  const glm::vec4 ct = c.projection(4.0f / 3.0f, 0.1f, 100.0f) * c.view() * glm::vec4(top, 1.0f);
  EXPECT_NEAR(ct.y / ct.w, 1.0f, 1e-4f);
  EXPECT_NEAR(cs::yaw_toward(c.forward()), 37.0f, 1e-3f);
  EXPECT_NEAR(cs::pitch_toward(c.forward()), -12.0f, 1e-3f);
}

struct FlyCase {
  float size;
  float relief;
  std::uint64_t seed;
};

class FlythroughProps : public ::testing::TestWithParam<FlyCase> {};

TEST_P(FlythroughProps, ThesisTestDriveProperties) {
  const FlyCase fc = GetParam();
  const cs::Terrain terrain({{fc.size, fc.size * 0.8f}, fc.relief, fc.seed, false});
  const cs::Flythrough path(terrain.area(), &terrain, fc.seed);
  EXPECT_DOUBLE_EQ(path.duration(), 60.0);
  const double speed = path.speed();
  EXPECT_GT(speed, 0.1);
  double min_rate = 1e9, max_rate = 0.0;
  cs::Camera prev = path.at(0.0);
  const double dt = 0.01;  // 100 Hz over the whole 60 s
  for (int i = 0; i <= 6000; ++i) {
    const double t = i * dt;
    const cs::Camera c = path.at(t);
    const float clearance = c.pos.y - terrain.height(c.pos.x, c.pos.z);
    ASSERT_GE(clearance, 3.0f) << "t=" << t;
    ASSERT_LE(clearance, 8.0f) << "t=" << t;
    ASSERT_TRUE(terrain.area().contains({c.pos.x, c.pos.z})) << "t=" << t;
    EXPECT_FLOAT_EQ(c.fov, 60.0f);
    if (i > 0) {
      const double v = glm::length(glm::dvec3(c.pos - prev.pos)) / dt;
      ASSERT_NEAR(v, speed, 0.02 * speed) << "t=" << t;
      const double w = angle_between(prev, c) / dt;
      ASSERT_GE(w, 10.0) << "t=" << t;
      ASSERT_LE(w, 270.0) << "t=" << t;
      min_rate = std::min(min_rate, w);
      max_rate = std::max(max_rate, w);
    }
    prev = c;
  }
  // "Rotations of different speed": slow and fast ones both occur.
  EXPECT_LT(min_rate, 60.0);
  EXPECT_GT(max_rate, 100.0);
  // Closed loop in position; tied to the clock (t wraps).
  expect_vec_near(path.at(60.0).pos, path.at(0.0).pos, 1e-3f);
  expect_vec_near(path.at(61.5).pos, path.at(1.5).pos, 1e-3f);
}

INSTANTIATE_TEST_SUITE_P(Scenes, FlythroughProps,
                         ::testing::Values(FlyCase{400, 12, 1}, FlyCase{400, 12, 2},
                                           FlyCase{36, 4, 3}, FlyCase{150, 20, 4},
                                           FlyCase{1500, 30, 5}, FlyCase{100, 0, 6}),
                         [](const ::testing::TestParamInfo<FlyCase>& i) {
                           return "size" + std::to_string(int(i.param.size)) + "_relief" +
                                  std::to_string(int(i.param.relief)) + "_seed" +
                                  std::to_string(i.param.seed);
                         });

TEST(Camera, TurnedByPixelsShiftsThePictureBySubPixels) {
  // What the camera saw at the centre lands (dx, dy) pixels right and down, at any pitch and
  // fov (the yaw sweeps the centre by cos(pitch)); checked by projecting it. Shifts of a pixel
  // or less, what it is for: a yaw at a steep pitch also rolls the picture (second order).
  const int w = 800, h = 600;
  for (float pitch : {-12.0f, 0.0f, 30.0f, 70.0f})
    for (float fov : {20.0f, 60.0f, 100.0f})
      for (glm::vec2 d :
           {glm::vec2(0.25f, 0.25f), glm::vec2(-0.5f, 1.0f), glm::vec2(1.0f, -1.0f)}) {
        cs::Camera c;
        c.pos = {5, 3, -2};
        c.yaw = 37.0f;
        c.pitch = pitch;
        c.fov = fov;
        const glm::vec3 seen = c.pos + 100.0f * c.forward();
        const cs::Camera t = cs::turned_by_pixels(c, d.x, d.y, h);
        const glm::vec4 clip =
            t.projection(float(w) / h, 0.1f, 1000.0f) * t.view() * glm::vec4(seen, 1.0f);
        EXPECT_NEAR(0.5f * clip.x / clip.w * w, d.x, 0.01f) << pitch << " " << fov;
        EXPECT_NEAR(-0.5f * clip.y / clip.w * h, d.y, 0.01f) << pitch << " " << fov;
      }
  cs::Camera c;
  c.pitch = cs::kMaxPitch;
  EXPECT_LE(cs::turned_by_pixels(c, 0, -5, 600).pitch, cs::kMaxPitch);  // clamped, not past
  EXPECT_EQ(cs::turned_by_pixels(c, 1, 1, 0).yaw, c.yaw);               // no frame: unchanged
}

TEST(Flythrough, DeterministicPerSeedAndFlatGroundWithoutTerrain) {
  const cs::Area area{{-80, -80}, {80, 80}};
  const cs::Flythrough a(area, nullptr, 9), b(area, nullptr, 9), c(area, nullptr, 10);
  int differ = 0;
  for (int i = 0; i < 600; ++i) {
    const double t = i * 0.1;
    const cs::Camera ca = a.at(t), cb = b.at(t), cc = c.at(t);
    EXPECT_EQ(ca.pos, cb.pos);
    EXPECT_EQ(ca.yaw, cb.yaw);
    EXPECT_EQ(ca.pitch, cb.pitch);
    EXPECT_GE(ca.pos.y, 3.0f);
    EXPECT_LE(ca.pos.y, 8.0f);
    differ += glm::length(ca.pos - cc.pos) > 0.5f;
  }
  EXPECT_GT(differ, 500);
}

TEST(Orbit, CirclesTheCentreLookingAtIt) {
  const cs::Orbit o({{10, 2, -5}, 30.0f, 12.0f, 20.0, 45.0f});
  EXPECT_DOUBLE_EQ(o.duration(), 20.0);
  for (int i = 0; i < 200; ++i) {
    const cs::Camera c = o.at(i * 0.1);
    EXPECT_NEAR(glm::length(glm::vec2(c.pos.x - 10, c.pos.z + 5)), 30.0f, 1e-3f);
    EXPECT_NEAR(c.pos.y, 14.0f, 1e-5f);
    expect_vec_near(c.forward(), glm::normalize(glm::vec3(10, 2, -5) - c.pos), 1e-4f);
    EXPECT_FLOAT_EQ(c.fov, 45.0f);
  }
  expect_vec_near(o.at(20.0).pos, o.at(0.0).pos, 1e-3f);
  expect_vec_near(o.at(5.0).pos, glm::vec3(40, 14, -5), 1e-3f);  // quarter turn
}

std::vector<cs::Keyframe> sample_keys() {
  return {{0.0, {0, 5, 0}, 350.0f, 0.0f, 60.0f},
          {2.0, {10, 6, 0}, 10.0f, 10.0f, 60.0f},
          {5.0, {20, 5, 10}, 100.0f, -10.0f, 70.0f},
          {6.0, {25, 7, 12}, 200.0f, 0.0f, 50.0f}};
}

TEST(Keyframes, PassesThroughEveryKeyframeAndHoldsTheEnds) {
  const auto keys = sample_keys();
  const cs::KeyframePath p(keys);
  EXPECT_DOUBLE_EQ(p.duration(), 6.0);
  for (const cs::Keyframe& k : keys) {
    const cs::Camera c = p.at(k.t);
    expect_vec_near(c.pos, k.pos, 1e-4f);
    EXPECT_NEAR(cs::wrap_degrees(c.yaw - k.yaw + 180.0f) - 180.0f, 0.0f, 1e-3f);
    EXPECT_NEAR(c.pitch, k.pitch, 1e-3f);
    EXPECT_NEAR(c.fov, k.fov, 1e-3f);
  }
  expect_vec_near(p.at(-3.0).pos, keys.front().pos, 1e-6f);
  expect_vec_near(p.at(99.0).pos, keys.back().pos, 1e-6f);
}

TEST(Keyframes, YawTakesTheShortestArc) {
  const cs::KeyframePath p(sample_keys());
  // 350 -> 10 goes through 0, never through 180.
  for (int i = 0; i <= 100; ++i) {
    const float y = p.at(2.0 * i / 100.0).yaw;
    EXPECT_TRUE(y >= 340.0f || y <= 20.0f) << y;
  }
}

TEST(Keyframes, ContinuousWithContinuousVelocity) {
  const cs::KeyframePath p(sample_keys());
  const double dt = 1e-3;
  for (int i = 1; i < 6000; ++i) {
    const double t = i * dt;
    const cs::Camera a = p.at(t - dt), b = p.at(t);
    ASSERT_LT(glm::length(b.pos - a.pos), 30.0f * float(dt)) << t;
    ASSERT_LT(angle_between(a, b), 400.0 * dt) << t;
  }
  for (double t : {2.0, 5.0}) {  // velocity from the left equals velocity from the right
    const double h = 1e-3;
    const glm::vec3 left = (p.at(t).pos - p.at(t - h).pos) / float(h);
    const glm::vec3 right = (p.at(t + h).pos - p.at(t).pos) / float(h);
    EXPECT_LT(glm::length(left - right), 0.05f * (glm::length(left) + 1.0f)) << t;
  }
}

struct KeyCase {
  const char* name;
  const char* text;
  ErrorCode code;
  const char* message_part;
};

const KeyCase kKeyCases[] = {
    {"missing", R"({})", ErrorCode::missing_key, "keyframes: required key missing"},
    {"unknown_root", R"({"keyframes":[],"loop":true})", ErrorCode::unknown_key,
     "loop: unknown key"},
    {"empty", R"({"keyframes":[]})", ErrorCode::out_of_range, "keyframes: need 1 to 100000"},
    {"not_array", R"({"keyframes":{}})", ErrorCode::wrong_type, "keyframes: expected an array"},
    {"unknown_key", R"({"keyframes":[{"t":0,"pos":[0,0,0],"yaw":0,"roll":3}]})",
     ErrorCode::unknown_key, "keyframes[0].roll: unknown key"},
    {"missing_pos", R"({"keyframes":[{"t":0,"yaw":0}]})", ErrorCode::missing_key,
     "keyframes[0].pos: required key missing"},
    {"pos_type", R"({"keyframes":[{"t":0,"pos":[0,0],"yaw":0}]})", ErrorCode::wrong_type,
     "keyframes[0].pos: expected an array of 3"},
    {"yaw_type", R"({"keyframes":[{"t":0,"pos":[0,0,0],"yaw":"north"}]})", ErrorCode::wrong_type,
     "keyframes[0].yaw: expected a number"},
    {"pitch_range", R"({"keyframes":[{"t":0,"pos":[0,0,0],"yaw":0,"pitch":91}]})",
     ErrorCode::out_of_range, "keyframes[0].pitch: out of range"},
    {"fov_range", R"({"keyframes":[{"t":0,"pos":[0,0,0],"yaw":0,"fov":0}]})",
     ErrorCode::out_of_range, "keyframes[0].fov: out of range"},
    {"t_negative", R"({"keyframes":[{"t":-1,"pos":[0,0,0],"yaw":0}]})", ErrorCode::out_of_range,
     "keyframes[0].t: out of range"},
    {"not_finite", R"({"keyframes":[{"t":0,"pos":[0,1e999,0],"yaw":0}]})", ErrorCode::not_finite,
     "number overflow"},
    {"not_increasing",
     R"({"keyframes":[{"t":1,"pos":[0,0,0],"yaw":0},{"t":1,"pos":[1,0,0],"yaw":0}]})",
     ErrorCode::not_increasing, "keyframes[1].t: time must be greater"},
    {"bad_json", "{\"keyframes\":[\n{\"t\":0,}]}", ErrorCode::bad_json,
     "bad JSON at line 2, column 8"},
};

class KeyframeErrors : public ::testing::TestWithParam<KeyCase> {};

TEST_P(KeyframeErrors, NamedCodeAndPath) {
  const KeyCase& k = GetParam();
  const cs::KeyframeResult r = cs::load_keyframes_text(k.text);
  ASSERT_FALSE(r) << k.name;
  EXPECT_EQ(r.error.code, k.code) << k.name << ": " << r.error.message;
  EXPECT_NE(r.error.message.find(k.message_part), std::string::npos)
      << k.name << ": '" << r.error.message << "'";
}

INSTANTIATE_TEST_SUITE_P(All, KeyframeErrors, ::testing::ValuesIn(kKeyCases),
                         [](const ::testing::TestParamInfo<KeyCase>& i) {
                           return std::string(i.param.name);
                         });

TEST(Keyframes, ValidFileDefaultsPitchAndFov) {
  const cs::KeyframeResult r =
      cs::load_keyframes_text(R"({"keyframes":[{"t":0,"pos":[1,2,3],"yaw":45}]})");
  ASSERT_TRUE(r) << r.error.message;
  ASSERT_EQ(r.keyframes.size(), 1u);
  EXPECT_EQ(r.keyframes[0].pitch, 0.0f);
  EXPECT_EQ(r.keyframes[0].fov, 60.0f);
  const cs::KeyframePath still(r.keyframes);
  expect_vec_near(still.at(3.0).pos, {1, 2, 3}, 0.0f);
}

TEST(MakePath, NamesFilesAndErrors) {
  const cs::Area area{{-50, -50}, {50, 50}};
  const cs::PathResult fly = cs::make_path("flythrough", area, nullptr, 1);
  ASSERT_TRUE(fly);
  EXPECT_NE(dynamic_cast<const cs::Flythrough*>(fly.path.get()), nullptr);
  const cs::PathResult orbit = cs::make_path("orbit", area, nullptr, 1);
  ASSERT_TRUE(orbit);
  EXPECT_TRUE(area.contains({orbit.path->at(3.0).pos.x, orbit.path->at(3.0).pos.z}));

  const auto file = std::filesystem::temp_directory_path() /
                    ("canopy-keys-" + std::to_string(::getpid()) + ".json");
  std::ofstream(file)
      << R"({"keyframes":[{"t":0,"pos":[0,5,0],"yaw":0},{"t":10,"pos":[10,5,0],"yaw":90}]})";
  const cs::PathResult keys = cs::make_path(file.string(), area, nullptr, 1);
  ASSERT_TRUE(keys) << keys.error.message;
  EXPECT_DOUBLE_EQ(keys.path->duration(), 10.0);
  std::filesystem::remove(file);

  const cs::PathResult missing = cs::make_path("/nonexistent/path.json", area, nullptr, 1);
  EXPECT_FALSE(missing);
  EXPECT_EQ(missing.error.code, ErrorCode::io);
  EXPECT_EQ(cs::make_path("", area, nullptr, 1).error.code, ErrorCode::bad_path);
}

}  // namespace
