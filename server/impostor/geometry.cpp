#include "impostor/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace canopy::impostor {
namespace {

constexpr float kPi = 3.14159265358979323846f;

bool finite(glm::vec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

float finite_or(float v, float fallback) {
  return std::isfinite(v) ? v : fallback;
}

}  // namespace

float safe_acos(float x) {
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

glm::vec3 safe_normalize(glm::vec3 v, glm::vec3 fallback) {
  if (!finite(v)) return fallback;
  const float len = glm::length(v);
  if (!(len > 1e-12f) || !std::isfinite(len)) return fallback;
  return v / len;
}

float angle_between(glm::vec3 a, glm::vec3 b) {
  return safe_acos(glm::dot(a, b));
}

CameraFrame make_frame(const Camera& c) {
  CameraFrame f;
  f.position = finite(c.position) ? c.position : glm::vec3(0.0f);
  f.vf = safe_normalize(c.forward, {0.0f, 0.0f, -1.0f});
  glm::vec3 up = safe_normalize(c.up, {0.0f, 1.0f, 0.0f});
  glm::vec3 right = glm::cross(f.vf, up);
  if (glm::length(right) < 1e-6f) {
    // forward parallel to up: pick any up orthogonal to forward
    up = std::abs(f.vf.y) < 0.9f ? glm::vec3(0.0f, 1.0f, 0.0f) : glm::vec3(0.0f, 0.0f, -1.0f);
    right = glm::cross(f.vf, up);
  }
  f.vr = glm::normalize(right);
  f.vu = glm::normalize(glm::cross(f.vr, f.vf));
  const float w = static_cast<float>(std::max(c.width_px, 1));
  const float h = static_cast<float>(std::max(c.height_px, 1));
  float aspect = finite_or(c.aspect, 0.0f);
  if (!(aspect > 0.0f)) aspect = w / h;
  f.cr = std::clamp(aspect, 1e-3f, 1e3f);
  const float vfov_deg = std::clamp(finite_or(c.vfov_deg, 60.0f), 0.01f, 179.9f);
  f.vfov = glm::radians(vfov_deg);
  f.tan_half_v = std::tan(f.vfov * 0.5f);
  f.tan_half_h = std::min(f.tan_half_v * f.cr, 1e4f);
  f.hfov = 2.0f * std::atan(f.tan_half_h);
  f.side_norm_h = std::sqrt(1.0f + f.tan_half_h * f.tan_half_h);
  f.side_norm_v = std::sqrt(1.0f + f.tan_half_v * f.tan_half_v);
  f.near_m = std::clamp(finite_or(c.near_m, 0.1f), 1e-6f, 1e6f);
  f.width_px = w;
  return f;
}

float bounding_c(const Cylinder& cyl) {
  const float r = std::max(finite_or(cyl.radius, 0.0f), 0.0f);
  const float hh = 0.5f * std::max(finite_or(cyl.height, 0.0f), 0.0f);
  return std::sqrt(r * r + hh * hh);
}

bool inside_cylinder(const Cylinder& cyl, glm::vec3 p) {
  const glm::vec3 d = p - cyl.centre;
  const float horizontal2 = d.x * d.x + d.z * d.z;
  return horizontal2 <= cyl.radius * cyl.radius && std::abs(d.y) <= 0.5f * cyl.height;
}

glm::vec3 world_to_model(glm::vec3 v, float yaw_deg) {
  return model_to_world(v, -yaw_deg);
}

glm::vec3 model_to_world(glm::vec3 v, float yaw_deg) {
  // Rotation by +yaw about +Y (right-handed): x' = x cos + z sin, z' = -x sin + z cos.
  const float a = glm::radians(finite_or(yaw_deg, 0.0f));
  const float cs = std::cos(a);
  const float sn = std::sin(a);
  return {v.x * cs + v.z * sn, v.y, -v.x * sn + v.z * cs};
}

}  // namespace canopy::impostor
