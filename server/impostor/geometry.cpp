#include "impostor/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace canopy::impostor {
namespace {

bool finite(glm::vec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

float finite_or(float v, float fallback) {
  return std::isfinite(v) ? v : fallback;
}

}  // namespace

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
