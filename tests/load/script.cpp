#include "load/script.hpp"

#include <algorithm>
#include <cmath>

#include "scene/camera.hpp"
#include "scene/rng.hpp"

namespace canopy::load {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kWalkStepS = 2.0;
constexpr double kWalkSpeed = 4.0;  // m/s

glm::vec2 walk_target(glm::vec2 p, double& heading, const scene::Area& inner, scene::Rng& rng) {
  heading += rng.uniform(-0.6, 0.6);
  glm::vec2 next = p + static_cast<float>(kWalkSpeed * kWalkStepS) *
                           glm::vec2(static_cast<float>(std::cos(heading)),
                                     static_cast<float>(std::sin(heading)));
  if (!inner.contains(next)) {  // turn back toward the centre, a little randomised
    const glm::vec2 to_c = inner.centre() - p;
    heading = std::atan2(static_cast<double>(to_c.y), static_cast<double>(to_c.x)) +
              rng.uniform(-0.4, 0.4);
    next = p + static_cast<float>(kWalkSpeed * kWalkStepS) *
                   glm::vec2(static_cast<float>(std::cos(heading)),
                             static_cast<float>(std::sin(heading)));
    next = glm::clamp(next, inner.min, inner.max);
  }
  return next;
}

}  // namespace

scene::Area area_from_bounds(const protocol::Bounds& b) {
  scene::Area a;
  a.min = {static_cast<float>(b.min[0]), static_cast<float>(b.min[2])};
  a.max = {static_cast<float>(b.max[0]), static_cast<float>(b.max[2])};
  const glm::vec2 c = a.centre();
  const glm::vec2 half = glm::max(0.5f * a.size(), glm::vec2(10.0f));
  a.min = c - half;
  a.max = c + half;
  return a;
}

std::vector<scene::Keyframe> random_walk(const scene::Area& area, float ground_y,
                                         std::uint64_t seed, double duration_s) {
  scene::Rng rng(scene::mix64(seed ^ 0x72616e646f6dULL));
  scene::Area inner;
  const glm::vec2 margin = 0.05f * area.size();
  inner.min = area.min + margin;
  inner.max = area.max - margin;
  glm::vec2 p(static_cast<float>(rng.uniform(inner.min.x, inner.max.x)),
              static_cast<float>(rng.uniform(inner.min.y, inner.max.y)));
  double heading = rng.uniform(-kPi, kPi);
  const int steps = static_cast<int>(std::ceil(std::max(duration_s, 1.0) / kWalkStepS)) + 2;
  std::vector<scene::Keyframe> keys;
  keys.reserve(static_cast<std::size_t>(steps));
  for (int i = 0; i < steps; ++i) {
    const glm::vec2 next = walk_target(p, heading, inner, rng);
    scene::Keyframe k;
    k.t = i * kWalkStepS;
    k.pos = {p.x, ground_y + static_cast<float>(rng.uniform(2.0, 10.0)), p.y};
    k.yaw = scene::yaw_toward(glm::vec3(next.x - p.x, 0.0f, next.y - p.y));
    k.pitch = static_cast<float>(rng.uniform(-12.0, 4.0));
    k.fov = 60.0f;
    keys.push_back(k);
    p = next;
  }
  return keys;
}

protocol::CameraPose to_pose(const scene::Camera& c) {
  protocol::CameraPose p;
  for (int i = 0; i < 3; ++i)
    p.pos[static_cast<std::size_t>(i)] =
        std::clamp(static_cast<double>(c.pos[i]), -protocol::kMaxCoord, protocol::kMaxCoord);
  p.yaw = protocol::normalize_yaw(static_cast<double>(c.yaw));
  // float 89.9f is a hair above 89.9: keep a margin inside the protocol range.
  p.pitch = std::clamp(static_cast<double>(c.pitch), -89.8, 89.8);
  p.fov = std::clamp(static_cast<double>(c.fov), protocol::kMinFov, protocol::kMaxFov);
  return p;
}

CameraScript::CameraScript(const ScriptSpec& spec, const protocol::Bounds& bounds) {
  const scene::Area area = area_from_bounds(bounds);
  const float ground = static_cast<float>(bounds.min[1]);
  switch (spec.kind) {
    case PathKind::flythrough:
      path_ = std::make_unique<scene::Flythrough>(area, nullptr, spec.seed);
      y_offset_ = ground;
      break;
    case PathKind::orbit:
      path_ = scene::make_path("orbit", area, nullptr, spec.seed).path;
      y_offset_ = ground;
      break;
    case PathKind::random:
      path_ = std::make_unique<scene::KeyframePath>(
          random_walk(area, ground, spec.seed, spec.duration_s + 10.0));
      break;
    case PathKind::file:
      path_ = std::make_unique<scene::KeyframePath>(
          spec.keyframes ? *spec.keyframes : std::vector<scene::Keyframe>{});
      break;
  }
  // Keyframe paths hold their ends; loop them so a phase-shifted client keeps moving.
  loop_ = spec.kind == PathKind::file || spec.kind == PathKind::random;
  offset_s_ = std::clamp(spec.phase, 0.0, 1.0) * period();
}

protocol::CameraPose CameraScript::at(double seconds) const {
  double t = seconds + offset_s_;
  if (loop_ && period() > 0.0) t = std::fmod(t, period());
  scene::Camera c = path_->at(t);
  c.pos.y += y_offset_;
  return to_pose(c);
}

}  // namespace canopy::load
