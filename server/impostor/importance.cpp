#include "impostor/importance.hpp"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

namespace canopy::impostor {
namespace {

constexpr float kPi = 3.14159265358979323846f;

glm::quat orientation(const CameraFrame& f) {
  // Columns: right, up, back (-forward) — a proper rotation matrix.
  const glm::mat3 m(f.vr, f.vu, -f.vf);
  return glm::normalize(glm::quat_cast(m));
}

}  // namespace

namespace importance_detail {

float in_view_importance(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl,
                         glm::vec3 to, float x, float z) {
  const float len = glm::length(to);
  const float d = std::max(len, 1e-9f);
  const float alpha = apparent_size(2.0f * cyl.radius, cyl.height, d, cam.tan_half_h, cam.cr);
  const float front = clamp01(cam.near_m / d);
  // theta = horizontal_angle(vf, vu, to/len) without normalising anything: in the orthonormal
  // camera frame, `to` projected onto the plane orthogonal to vu is (x, z), so
  // cos(theta) = z / |(x, z)|. As there, no horizontal part (or a degenerate or non-finite
  // `to`: both comparisons fail) gives 0.
  const float hyp = std::sqrt(x * x + z * z);
  const float theta = len > 1e-12f && hyp > 1e-9f * len ? safe_acos(z / hyp) : 0.0f;
  const float centring = clamp01((cam.hfov - 2.0f * theta) / cam.hfov);
  const float wsum = cfg.ks + cfg.kf + cfg.kc;
  if (!(wsum > 0.0f)) return 0.0f;
  return clamp01((cfg.ks * alpha + cfg.kf * front + cfg.kc * centring) / wsum);
}

}  // namespace importance_detail

Camera secondary_view(const Camera& prev, const Camera& now, float k) {
  Camera s = now;
  if (!std::isfinite(k) || k <= 0.0f) return s;
  const glm::vec3 moved = now.position - prev.position;
  const glm::vec3 pos = now.position + k * moved;
  if (std::isfinite(pos.x) && std::isfinite(pos.y) && std::isfinite(pos.z)) s.position = pos;

  const CameraFrame fp = make_frame(prev);
  const CameraFrame fn = make_frame(now);
  glm::quat delta = orientation(fn) * glm::inverse(orientation(fp));
  if (delta.w < 0.0f) delta = -delta;  // shortest way round
  const float angle = 2.0f * safe_acos(delta.w);
  const glm::vec3 axis(delta.x, delta.y, delta.z);
  const float axis_len = glm::length(axis);
  if (!(angle > 1e-6f) || !(axis_len > 1e-9f)) return s;
  const float extrapolated = std::min(angle * k, kPi);
  const glm::quat step = glm::angleAxis(extrapolated, axis / axis_len);
  s.forward = step * fn.vf;
  s.up = step * fn.vu;
  return s;
}

}  // namespace canopy::impostor
