// impostor/geometry.hpp — camera and bounding-cylinder maths shared by the policy.
//
// Usage: describe the viewer with Camera (world space, metres, Y up), turn it into a sanitised
// orthonormal CameraFrame with make_frame() once per frame, then ask the helpers below.
// Every function returns finite values for any finite input (degenerate vectors fall back to
// documented defaults; FOV is clamped to [0.01, 179.9] degrees; distances are floored at 1e-9).
// Does NOT: cull (the caller hands in the visible objects), or know about GL conventions.
// Thread-safety: pure functions.
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace canopy::impostor {

struct Camera {
  glm::vec3 position{0.0f};
  glm::vec3 forward{0.0f, 0.0f, -1.0f};  // need not be normalised
  glm::vec3 up{0.0f, 1.0f, 0.0f};        // need not be orthogonal to forward
  float vfov_deg = 60.0f;                // VERTICAL field of view
  float aspect = 0.0f;                   // width/height; 0 = width_px/height_px
  float near_m = 0.1f;                   // near-plane distance dn
  int width_px = 800;
  int height_px = 600;
};

// Sanitised, orthonormal view of a Camera.
struct CameraFrame {
  glm::vec3 position{0.0f};
  glm::vec3 vf{0.0f, 0.0f, -1.0f};  // forward
  glm::vec3 vu{0.0f, 1.0f, 0.0f};   // up, orthogonal to vf
  glm::vec3 vr{1.0f, 0.0f, 0.0f};   // right
  float hfov = 1.0f;                // horizontal FOV, radians (the FOV of eq 5.2)
  float vfov = 1.0f;                // vertical FOV, radians
  float tan_half_h = 0.5f;
  float tan_half_v = 0.5f;
  float side_norm_h = 1.0f;  // sqrt(1 + tan_half_h^2): normalises the side-plane test
  float side_norm_v = 1.0f;
  float cr = 1.0f;  // screen x/y ratio
  float near_m = 0.1f;
  float width_px = 800.0f;
};

CameraFrame make_frame(const Camera& c);

// Upright bounding cylinder of an object in world space. centre = the middle of the axis.
struct Cylinder {
  glm::vec3 centre{0.0f};
  float radius = 0.0f;  // w/2
  float height = 0.0f;  // h
};

// c of GREMM.md §1: the largest distance from the cylinder centre to a point inside it.
inline float bounding_c(const Cylinder& cyl);

// True when `p` lies inside or on the cylinder (the camera-inside rule for critical objects).
inline bool inside_cylinder(const Cylinder& cyl, glm::vec3 p);

// acos with its argument clamped to [-1, 1] (a NaN argument gives pi/2).
inline float safe_acos(float x);

// v normalised, or `fallback` when |v| is tiny or not finite.
inline glm::vec3 safe_normalize(glm::vec3 v, glm::vec3 fallback);

// A world-space direction expressed in the frame of a model placed with yaw `yaw_deg`
// (rotation about +Y, counter-clockwise seen from above): the inverse rotation.
glm::vec3 world_to_model(glm::vec3 world_dir, float yaw_deg);
glm::vec3 model_to_world(glm::vec3 model_dir, float yaw_deg);

// Angle between two unit vectors in radians, clamped (dot slightly above 1 gives 0).
inline float angle_between(glm::vec3 a, glm::vec3 b);

// GREMM.md §10's angle test, shared by Metrics (failures, pops) and the planner's failure rule
// so the two never disagree: is the angle between unit vectors a and b at least `angle_rad`,
// less a relative 1e-6? The dot decides unless it is within rounding of cos(angle); the acos
// is taken only there.
class AngleAtLeast {
 public:
  explicit AngleAtLeast(float angle_rad) : rad_(angle_rad * (1.0f - 1e-6f)), cos_(std::cos(rad_)) {}
  bool operator()(glm::vec3 a, glm::vec3 b) const {
    return glm::dot(a, b) < cos_ + 1e-5f && angle_between(a, b) >= rad_;
  }
  [[nodiscard]] float radians() const { return rad_; }  // the angle as compared

 private:
  float rad_;
  float cos_;
};

// --- inline definitions: these run per object per frame in the planner's hot loop, so they are
// defined here where every caller (planner, cache, importance) can inline them.

namespace geometry_detail {
inline bool finite3(glm::vec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
inline float finite_or(float v, float fallback) {
  return std::isfinite(v) ? v : fallback;
}
}  // namespace geometry_detail

inline float safe_acos(float x) {
  constexpr float kPi = 3.14159265358979323846f;
  if (std::isnan(x)) return kPi * 0.5f;
  x = std::clamp(x, -1.0f, 1.0f);
  // Abramowitz & Stegun 4.4.46: acos(t) = sqrt(1-t) * P7(t) on [0,1], |error| <= 2e-8;
  // several times faster than acosf and as accurate at float precision.
  const float t = std::abs(x);
  float p = -0.0012624911f;
  p = p * t + 0.0066700901f;
  p = p * t - 0.0170881256f;
  p = p * t + 0.0308918810f;
  p = p * t - 0.0501743046f;
  p = p * t + 0.0889789874f;
  p = p * t - 0.2145988016f;
  p = p * t + 1.5707963050f;
  const float r = std::sqrt(1.0f - t) * p;
  return x >= 0.0f ? r : kPi - r;
}

inline glm::vec3 safe_normalize(glm::vec3 v, glm::vec3 fallback) {
  if (!geometry_detail::finite3(v)) return fallback;
  const float len = glm::length(v);
  if (!(len > 1e-12f) || !std::isfinite(len)) return fallback;
  return v / len;
}

inline float angle_between(glm::vec3 a, glm::vec3 b) {
  return safe_acos(glm::dot(a, b));
}

inline float bounding_c(const Cylinder& cyl) {
  const float r = std::max(geometry_detail::finite_or(cyl.radius, 0.0f), 0.0f);
  const float hh = 0.5f * std::max(geometry_detail::finite_or(cyl.height, 0.0f), 0.0f);
  return std::sqrt(r * r + hh * hh);
}

inline bool inside_cylinder(const Cylinder& cyl, glm::vec3 p) {
  const glm::vec3 d = p - cyl.centre;
  const float horizontal2 = d.x * d.x + d.z * d.z;
  return horizontal2 <= cyl.radius * cyl.radius && std::abs(d.y) <= 0.5f * cyl.height;
}

}  // namespace canopy::impostor
