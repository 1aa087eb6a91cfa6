// Camera paths: Camera at(seconds). Three kinds:
//  - Flythrough: the thesis test drive (GREMM section 10, thesis 6.2). A closed, seeded
//    loop (centripetal Catmull-Rom through jittered points around the area centre, inside
//    75 % of the half-extent, radius at most 150 m) flown in `duration` (60 s) at constant
//    3-D speed, 3-8 m above the ground (ground smoothed along the path, then clamped into
//    the band). Rotation is independent of motion: the yaw rate eases between random levels
//    (log-uniform in [1.25 * min_rate, 0.92 * max_rate]) every 1.5-5 s and keeps its sign
//    (a reversal would pass through zero and break the lower bound); pitch sways slowly
//    (< 7 deg/s), so the angular speed stays within [10, 270] deg/s. Time past the end
//    wraps (the position loop is closed; orientation is not periodic).
//  - Orbit: circles a centre at a radius and height, looking at the centre.
//  - KeyframePath: JSON {"keyframes":[{"t":0,"pos":[x,y,z],"yaw":0,"pitch":0,"fov":60},..]}
//    (pitch, fov optional; t strictly increasing); cubic Hermite with Catmull-Rom
//    (finite-difference) tangents on position, yaw (unwrapped along the shortest arc),
//    pitch and fov; passes through every keyframe; holds the ends outside [t0, tN].
// Every path is deterministic (same inputs -> same cameras) and immutable after
// construction: at() may be called from any thread. No GL.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "scene/bounds.hpp"
#include "scene/camera.hpp"
#include "scene/error.hpp"

namespace canopy::scene {

class Terrain;

class CameraPath {
 public:
  virtual ~CameraPath() = default;
  virtual Camera at(double seconds) const = 0;
  virtual double duration() const = 0;  // seconds: one loop / orbit period / last keyframe
};

struct FlythroughConfig {
  double duration = 0.0;       // 0: 60 s
  float min_clearance = 0.0f;  // 0: 3 m
  float max_clearance = 0.0f;  // 0: 8 m
  float min_rate = 0.0f;       // 0: 10 deg/s
  float max_rate = 0.0f;       // 0: 270 deg/s
  float fov = 0.0f;            // 0: 60 deg
  float max_radius = 0.0f;     // 0: 150 m
};

class Flythrough final : public CameraPath {
 public:
  // terrain may be null (flat ground y = 0); it is only read during construction.
  Flythrough(const Area& area, const Terrain* terrain, std::uint64_t seed,
             const FlythroughConfig& config = {});
  Camera at(double seconds) const override;
  double duration() const override { return duration_; }
  double length() const { return cumulative_.back(); }   // metres per loop
  double speed() const { return length() / duration_; }  // metres per second

 private:
  struct RateSegment {
    double start, length, level0, level1, yaw0;
  };
  glm::vec3 position(double s) const;
  float yaw(double t) const;
  float pitch(double t) const;

  double duration_ = 60.0;
  float fov_ = 60.0f;
  std::vector<glm::vec3> samples_;  // closed polyline; last == first
  std::vector<double> cumulative_;  // arc length at each sample
  std::vector<RateSegment> rates_;
  double direction_ = 1.0;  // yaw rate sign
  double pitch_phase_[2] = {0.0, 0.0};
};

struct OrbitConfig {
  glm::vec3 centre{0.0f};  // looked at
  float radius = 0.0f;     // 0: 50 m
  float height = 0.0f;     // above centre.y; 0: 20 m
  double period = 0.0;     // 0: 60 s
  float fov = 0.0f;        // 0: 60 deg
};

class Orbit final : public CameraPath {
 public:
  explicit Orbit(const OrbitConfig& config);
  Camera at(double seconds) const override;
  double duration() const override { return config_.period; }

 private:
  OrbitConfig config_;
};

struct Keyframe {
  double t = 0.0;
  glm::vec3 pos{0.0f};
  float yaw = 0.0f;
  float pitch = 0.0f;
  float fov = 60.0f;
};

struct KeyframeResult {
  std::vector<Keyframe> keyframes;
  Error error;
  explicit operator bool() const { return error.code == ErrorCode::none; }
};

KeyframeResult load_keyframes_json(const nlohmann::json& doc);
KeyframeResult load_keyframes_text(const std::string& text);
KeyframeResult load_keyframes_file(const std::filesystem::path& path);

class KeyframePath final : public CameraPath {
 public:
  explicit KeyframePath(std::vector<Keyframe> keys);  // keys validated, non-empty
  Camera at(double seconds) const override;
  double duration() const override { return keys_.back().t; }

 private:
  std::vector<Keyframe> keys_;  // yaw unwrapped
};

struct PathResult {
  std::unique_ptr<CameraPath> path;
  Error error;
  explicit operator bool() const { return path != nullptr; }
};

// "flythrough", "orbit" (around the area centre, outside-in) or a keyframe file.
PathResult make_path(const std::string& name_or_file, const Area& area, const Terrain* terrain,
                     std::uint64_t seed);

}  // namespace canopy::scene
