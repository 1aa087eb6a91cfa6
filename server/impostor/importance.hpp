// impostor/importance.hpp — how much an object matters this frame, eq 5.1-5.5.
//
// tau(o) = (wp*g(o,view) + ws*g(o,secview) + wr*rnd01) / (wp+ws+wr), in [0,1], where
// g(o,view) = (ks*alpha + kf*(dn/d) + kc*(FOV-2*theta)/FOV) / (ks+kf+kc) for an object in view
// and 0 otherwise. Each factor has its own function so each equation is tested on its own.
// Does NOT: cull, or decide anything (the planner compares tau with the critical threshold).
// Thread-safety: pure functions; random01 is a stateless hash (same inputs, same value).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <glm/geometric.hpp>

#include "impostor/config.hpp"
#include "impostor/geometry.hpp"

namespace canopy::impostor {

// alpha of eq 5.2 (apparent size): h*w*cr / (4 d^2 tan^2(FOV/2)) while w < d tan(FOV/2) and
// h < (d/cr) tan(FOV/2); 1 once either bound is reached. FOV = horizontal FOV.
inline float apparent_size(float w, float h, float d, float tan_half_hfov, float cr);

// theta of eq 5.2: angle between vf and u projected onto the plane orthogonal to vu (radians,
// acos clamped). u pointing straight along vu (no horizontal part) gives 0.
inline float horizontal_angle(glm::vec3 vf, glm::vec3 vu, glm::vec3 u);

// Whether the bounding sphere (centre, c) touches the view frustum (no far plane).
inline bool in_view(const CameraFrame& cam, glm::vec3 centre, float c);

// g(o, view) of eq 5.2/5.3, in [0,1].
inline float view_importance(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl);

// The same value as view_importance(cfg, cam, cyl), for a caller that already has
// c = bounding_c(cyl) and to = cyl.centre - cam.position (the planner, once per object per view).
inline float view_importance_from(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl,
                                  float c, glm::vec3 to);

// The dead-reckoned secondary view of eq 5.4-5.5: psi = now - prev (translation and rotation),
// secondary = now + k*psi. The rotation is extrapolated as k times the rotation taking prev's
// orientation to now's (angle capped at 180 degrees). Zero motion returns `now`.
Camera secondary_view(const Camera& prev, const Camera& now, float k);

// Deterministic uniform value in [0,1) from (seed, frame, object): a splitmix64 hash, so the
// random term does not depend on the order objects are visited in.
inline float random01(std::uint64_t seed, std::uint64_t frame, std::uint32_t object);

// tau of eq 5.1, in [0,1], from the two g values and the random draw.
inline float importance(const Config& cfg, float g_primary, float g_secondary, float rnd01);

// --- inline definitions: run per object per frame in the planner's hot loop.

namespace importance_detail {
inline float clamp01(float v) {
  return std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
}
}  // namespace importance_detail

inline float apparent_size(float w, float h, float d, float tan_half_hfov, float cr) {
  if (!std::isfinite(w) || !std::isfinite(h) || !std::isfinite(d)) return 0.0f;
  if (w <= 0.0f || h <= 0.0f) return 0.0f;
  const float half_width = d * tan_half_hfov;  // half of the view's width at distance d
  if (w >= half_width || h >= (d / cr) * tan_half_hfov) return 1.0f;
  // Here d > 0 and half_width > w > 0, so the denominator is positive and finite.
  return importance_detail::clamp01(h * w * cr / (4.0f * half_width * half_width));
}

inline float horizontal_angle(glm::vec3 vf, glm::vec3 vu, glm::vec3 u) {
  const glm::vec3 p = u - glm::dot(u, vu) * vu;
  const float len = glm::length(p);
  if (!(len > 1e-9f)) return 0.0f;
  return safe_acos(glm::dot(vf, p / len));
}

namespace importance_detail {
// in_view() for d = centre - cam.position.
inline bool in_view_to(const CameraFrame& cam, glm::vec3 d, float c) {
  const float z = glm::dot(d, cam.vf);  // depth along the view
  if (z + c < cam.near_m) return false;
  // Side planes: distance of the centre from the plane x = z*tan (normalised by sqrt(1+tan^2)).
  const float x = glm::dot(d, cam.vr);
  if (std::abs(x) - z * cam.tan_half_h > c * cam.side_norm_h) return false;
  const float y = glm::dot(d, cam.vu);
  if (std::abs(y) - z * cam.tan_half_v > c * cam.side_norm_v) return false;
  return true;
}
}  // namespace importance_detail

inline bool in_view(const CameraFrame& cam, glm::vec3 centre, float c) {
  return importance_detail::in_view_to(cam, centre - cam.position, c);
}

namespace importance_detail {
// view_importance_from() past the frustum test: (x, z) are the centre's camera-space
// coordinates along vr and vf. Out of line on purpose: most objects fail the frustum test, and
// that part is small enough to inline into the caller's loop.
float in_view_importance(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl,
                         glm::vec3 to, float x, float z);
}  // namespace importance_detail

inline float view_importance_from(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl,
                                  float c, glm::vec3 to) {
  // in_view(), keeping the camera-space coordinates (x, z) of the centre for theta.
  const float z = glm::dot(to, cam.vf);
  if (z + c < cam.near_m) return 0.0f;
  const float x = glm::dot(to, cam.vr);
  if (std::abs(x) - z * cam.tan_half_h > c * cam.side_norm_h) return 0.0f;
  const float y = glm::dot(to, cam.vu);
  if (std::abs(y) - z * cam.tan_half_v > c * cam.side_norm_v) return 0.0f;
  return importance_detail::in_view_importance(cfg, cam, cyl, to, x, z);
}

inline float view_importance(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl) {
  return view_importance_from(cfg, cam, cyl, bounding_c(cyl), cyl.centre - cam.position);
}

inline float random01(std::uint64_t seed, std::uint64_t frame, std::uint32_t object) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + frame * 0xBF58476D1CE4E5B9ull + object;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<float>(z >> 40) * (1.0f / 16777216.0f);  // 24 bits -> [0,1)
}

inline float importance(const Config& cfg, float g_primary, float g_secondary, float rnd01) {
  const float wsum = cfg.wp + cfg.ws + cfg.wr;
  if (!(wsum > 0.0f)) return 0.0f;
  using importance_detail::clamp01;
  return clamp01(
      (cfg.wp * clamp01(g_primary) + cfg.ws * clamp01(g_secondary) + cfg.wr * clamp01(rnd01)) /
      wsum);
}

}  // namespace canopy::impostor
