// Camera scripts for canopy-load: each client flies its own seeded / phase-shifted copy of a
// path from the scene module (Flythrough, Orbit, KeyframePath) or a seeded random walk (built
// as keyframes). The area comes from the server's welcome (scene bounds); there is no terrain:
// generated paths fly over flat ground at the bounds' lowest y. Keyframe paths (a file, the
// random walk) loop after their last keyframe. Immutable after construction:
// at() is const and deterministic (same inputs -> same cameras).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "load/options.hpp"
#include "protocol/protocol.hpp"
#include "scene/paths.hpp"

namespace canopy::load {

// Ground rectangle of the bounds (x, z), grown to at least 20 m x 20 m around its centre.
scene::Area area_from_bounds(const protocol::Bounds& bounds);

// Seeded random walk over `area` (shrunk by 10 %), a keyframe every 2 s at about 4 m/s,
// 2-10 m above ground_y, looking roughly along the direction of travel; covers duration_s.
std::vector<scene::Keyframe> random_walk(const scene::Area& area, float ground_y,
                                         std::uint64_t seed, double duration_s);

// Clamps a scene camera into the protocol's ranges (pitch, fov, |pos|) and converts it.
protocol::CameraPose to_pose(const scene::Camera& camera);

struct ScriptSpec {
  PathKind kind = PathKind::flythrough;
  const std::vector<scene::Keyframe>* keyframes = nullptr;  // PathKind::file, not owned
  std::uint64_t seed = 1;
  double phase = 0.0;       // 0..1, fraction of one period to start at
  double duration_s = 60.0; // how long the client will fly (random walk length)
};

class CameraScript {
 public:
  CameraScript(const ScriptSpec& spec, const protocol::Bounds& bounds);
  // The camera `seconds` after the client started.
  protocol::CameraPose at(double seconds) const;
  double period() const { return path_->duration(); }

 private:
  std::unique_ptr<scene::CameraPath> path_;
  double offset_s_ = 0.0;
  float y_offset_ = 0.0f;
  bool loop_ = false;  // keyframe paths wrap at their last keyframe
};

}  // namespace canopy::load
