#include "impostor/importance.hpp"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

namespace canopy::impostor {
namespace {

constexpr float kPi = 3.14159265358979323846f;

float clamp01(float v) {
  return std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
}

glm::quat orientation(const CameraFrame& f) {
  // Columns: right, up, back (-forward) — a proper rotation matrix.
  const glm::mat3 m(f.vr, f.vu, -f.vf);
  return glm::normalize(glm::quat_cast(m));
}

}  // namespace

float apparent_size(float w, float h, float d, float tan_half_hfov, float cr) {
  if (!std::isfinite(w) || !std::isfinite(h) || !std::isfinite(d)) return 0.0f;
  if (w <= 0.0f || h <= 0.0f) return 0.0f;
  const float half_width = d * tan_half_hfov;  // half of the view's width at distance d
  if (w >= half_width || h >= (d / cr) * tan_half_hfov) return 1.0f;
  // Here d > 0 and half_width > w > 0, so the denominator is positive and finite.
  return clamp01(h * w * cr / (4.0f * half_width * half_width));
}

float horizontal_angle(glm::vec3 vf, glm::vec3 vu, glm::vec3 u) {
  const glm::vec3 p = u - glm::dot(u, vu) * vu;
  const float len = glm::length(p);
  if (!(len > 1e-9f)) return 0.0f;
  return safe_acos(glm::dot(vf, p / len));
}

bool in_view(const CameraFrame& cam, glm::vec3 centre, float c) {
  const glm::vec3 d = centre - cam.position;
  const float z = glm::dot(d, cam.vf);  // depth along the view
  const float x = glm::dot(d, cam.vr);
  const float y = glm::dot(d, cam.vu);
  if (z + c < cam.near_m) return false;
  // Side planes: distance of the centre from the plane x = z*tan (normalised by sqrt(1+tan^2)).
  const float nh = cam.side_norm_h;
  const float nv = cam.side_norm_v;
  if (std::abs(x) - z * cam.tan_half_h > c * nh) return false;
  if (std::abs(y) - z * cam.tan_half_v > c * nv) return false;
  return true;
}

float view_importance(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl) {
  const float c = bounding_c(cyl);
  if (!in_view(cam, cyl.centre, c)) return 0.0f;
  const glm::vec3 to = cyl.centre - cam.position;
  const float d = std::max(glm::length(to), 1e-9f);
  const glm::vec3 u = safe_normalize(to, cam.vf);
  const float alpha = apparent_size(2.0f * cyl.radius, cyl.height, d, cam.tan_half_h, cam.cr);
  const float front = clamp01(cam.near_m / d);
  const float theta = horizontal_angle(cam.vf, cam.vu, u);
  const float centring = clamp01((cam.hfov - 2.0f * theta) / cam.hfov);
  const float wsum = cfg.ks + cfg.kf + cfg.kc;
  if (!(wsum > 0.0f)) return 0.0f;
  return clamp01((cfg.ks * alpha + cfg.kf * front + cfg.kc * centring) / wsum);
}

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

float random01(std::uint64_t seed, std::uint64_t frame, std::uint32_t object) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + frame * 0xBF58476D1CE4E5B9ull + object;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<float>(z >> 40) * (1.0f / 16777216.0f);  // 24 bits -> [0,1)
}

float importance(const Config& cfg, float g_primary, float g_secondary, float rnd01) {
  const float wsum = cfg.wp + cfg.ws + cfg.wr;
  if (!(wsum > 0.0f)) return 0.0f;
  return clamp01(
      (cfg.wp * clamp01(g_primary) + cfg.ws * clamp01(g_secondary) + cfg.wr * clamp01(rnd01)) /
      wsum);
}

}  // namespace canopy::impostor
