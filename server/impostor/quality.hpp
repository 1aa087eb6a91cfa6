// impostor/quality.hpp — how good a representation is: aspects 5.9, 5.12, 5.14, 5.18, the
// object quality (weighted mean of the aspects) and the scene quality (GREMM.md §5).
//
// Every aspect is in [0,1], 1 = perfect; true geometry at full LOD has q = 1. View directions
// are MODEL-space unit vectors from the object towards the viewer, so all instances of a
// model share impostors. All functions are total: no NaN or Inf for any input.
// Does NOT: look anything up (see cache.hpp). Thread-safety: pure functions.
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "impostor/config.hpp"
#include "impostor/geometry.hpp"

namespace canopy::impostor {

// The angle between two unit vectors (radians), accurate also when it is tiny; never NaN.
inline float view_angle(glm::vec3 a, glm::vec3 b);

// Eq 5.9: 1 - acos(vo.vr)/k if vo.vr > 0 and acos(vo.vr) < k, else 0 (k in radians; vo.vr
// clamped to [-1,1]).
float gamma_dir(glm::vec3 vo, glm::vec3 vr, float k_rad);

// The error of eq 5.12, |do*c/(do-c) - dr*c/(dr-c)|. Singular at d = c: when either distance
// is not above c (camera within the bounds) it returns kInfiniteError (a finite sentinel).
inline constexpr float kInfiniteError = 3.0e38f;
float perspective_error(float d_o, float d_r, float c);

// Eq 5.12: 1 - e/k if e < k, else 0.
float gamma_persp(float d_o, float d_r, float c, float k);

// Eq 5.14 (with 5.13) by what the LOD loses on screen: e = (1 - lod_quality) * ri* pixels for
// a tree that needs ri* texels; 1 - e/k if e < k, else 0. k <= 0 gives the thesis's plain form:
// the quality value of the LOD the impostor was rendered from, clamped to [0,1].
inline float gamma_lod(float lod_quality, float ri_star, float k_px);

// Quality value of LOD `lod` when the model gives none: step^lod (LOD 0 = 1).
float lod_quality(int lod, float step);

// Eq 5.15-5.16: the optimal texel count ri* = rs*wi/ws with ws = 2 d tan(FOV/2), capped at 1e9.
inline float optimal_texels(float screen_px, float wi, float d, float tan_half_fov);

// Eq 5.18: (ri/ri*)^2 if ri < ri* and ri < rmax, else 1.
float gamma_res(float ri, float ri_star, float rmax);

struct Aspects {
  float dir = 1.0f;
  float persp = 1.0f;
  float lod = 1.0f;
  float res = 1.0f;
};

// Object quality: sum_j w_j gamma_j / sum_j w_j (weights w_dir, w_persp, w_lod, w_res).
float object_quality(const Config& cfg, const Aspects& a);

// Scene quality (cmin*qmin + cmax*qmax + cmean*sum(i_j q_j)/sum(i_j)) / (cmin+cmax+cmean),
// accumulated one object at a time. An empty scene has quality 1; if every importance is 0 the
// mean is unweighted.
class SceneQuality {
 public:
  void add(float q, float importance);
  [[nodiscard]] float value(const Config& cfg) const;
  [[nodiscard]] float min() const { return qmin_; }  // its parts: the worst object (1 if none)
  [[nodiscard]] float mean() const;                  // ... and the importance-weighted mean
  [[nodiscard]] int count() const { return n_; }

 private:
  [[nodiscard]] double weighted_mean() const;
  double weighted_ = 0.0;
  double weights_ = 0.0;
  double plain_ = 0.0;
  float qmin_ = 1.0f;
  float qmax_ = 0.0f;
  int n_ = 0;
};

namespace quality_detail {
inline float clamp01(float v) {
  return std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
}
}  // namespace quality_detail

// Inline: the cache evaluates it for every candidate impostor, every object, every frame.
inline float view_angle(glm::vec3 a, glm::vec3 b) {
  const float dot = glm::dot(a, b);
  if (dot > 0.9999f) {
    // Tiny angles: acos(dot ~ 1) loses digits; asin(|a x b|) ~ s + s^3/6 is exact here.
    const float s = glm::length(glm::cross(a, b));
    return s + s * s * s * (1.0f / 6.0f);
  }
  return safe_acos(dot);
}

// Inline: the cache evaluates it for every candidate impostor.
inline float gamma_lod(float lod_quality, float ri_star, float k_px) {
  const float q = quality_detail::clamp01(lod_quality);
  if (!(k_px > 0.0f)) return q;
  if (!(q < 1.0f)) return 1.0f;  // nothing lost, however large the tree
  const float e = (1.0f - q) * (std::isfinite(ri_star) ? std::max(ri_star, 0.0f) : 3.0e38f);
  return e < k_px ? quality_detail::clamp01(1.0f - e / k_px) : 0.0f;
}

// Inline: the planner asks for every object of every frame.
inline float optimal_texels(float screen_px, float wi, float d, float tan_half_fov) {
  const float ws = 2.0f * std::max(d, 1e-9f) * std::max(tan_half_fov, 1e-9f);
  const float r = screen_px * wi / ws;
  if (!std::isfinite(r)) return 1e9f;
  return std::clamp(r, 0.0f, 1e9f);
}

// Inline: the planner adds every object of every frame.
inline void SceneQuality::add(float q, float imp) {
  q = quality_detail::clamp01(q);
  imp = quality_detail::clamp01(imp);
  weighted_ += static_cast<double>(q) * static_cast<double>(imp);
  weights_ += static_cast<double>(imp);
  plain_ += static_cast<double>(q);
  qmin_ = n_ == 0 ? q : std::min(qmin_, q);
  qmax_ = n_ == 0 ? q : std::max(qmax_, q);
  ++n_;
}

}  // namespace canopy::impostor
