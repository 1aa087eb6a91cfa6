#include "impostor/quality.hpp"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>

#include "impostor/geometry.hpp"

namespace canopy::impostor {
namespace {

float clamp01(float v) {
  return std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
}

// d*c/(d-c) for d > c; the caller guarantees d > c.
float projected(float d, float c) {
  return d * c / (d - c);
}

}  // namespace

float gamma_dir(glm::vec3 vo, glm::vec3 vr, float k_rad) {
  const float dot = glm::dot(vo, vr);
  if (!(dot > 0.0f) || !(k_rad > 0.0f)) return 0.0f;
  const float a = view_angle(vo, vr);
  if (!(a < k_rad)) return 0.0f;
  return clamp01(1.0f - a / k_rad);
}

float perspective_error(float d_o, float d_r, float c) {
  if (!std::isfinite(d_o) || !std::isfinite(d_r) || !std::isfinite(c)) return kInfiniteError;
  c = std::max(c, 0.0f);
  // Keep a relative margin above c so d - c never underflows into a huge quotient.
  const float lo = c * (1.0f + 1e-4f);
  if (d_o <= lo || d_r <= lo) return c == 0.0f && d_o > 0.0f && d_r > 0.0f ? 0.0f : kInfiniteError;
  const float e = std::abs(projected(d_o, c) - projected(d_r, c));
  return std::isfinite(e) ? std::min(e, kInfiniteError) : kInfiniteError;
}

float gamma_persp(float d_o, float d_r, float c, float k) {
  if (!(k > 0.0f)) return 0.0f;
  const float e = perspective_error(d_o, d_r, c);
  if (e >= k) return 0.0f;
  return clamp01(1.0f - e / k);
}

float lod_quality(int lod, float step) {
  if (lod <= 0) return 1.0f;
  return clamp01(std::pow(clamp01(step), static_cast<float>(lod)));
}

float gamma_res(float ri, float ri_star, float rmax) {
  if (!(ri_star > 0.0f)) return 1.0f;  // nothing to resolve
  if (ri >= ri_star || ri >= rmax) return 1.0f;
  if (!(ri > 0.0f)) return 0.0f;
  const float ratio = ri / ri_star;
  return clamp01(ratio * ratio);
}

float object_quality(const Config& cfg, const Aspects& a) {
  const float wsum = cfg.w_dir + cfg.w_persp + cfg.w_lod + cfg.w_res;
  if (!(wsum > 0.0f)) return clamp01(a.dir);
  const float s = cfg.w_dir * clamp01(a.dir) + cfg.w_persp * clamp01(a.persp) +
                  cfg.w_lod * clamp01(a.lod) + cfg.w_res * clamp01(a.res);
  return clamp01(s / wsum);
}

double SceneQuality::weighted_mean() const {
  if (n_ == 0) return 1.0;
  return weights_ > 1e-12 ? weighted_ / weights_ : plain_ / n_;
}

float SceneQuality::mean() const {
  return static_cast<float>(weighted_mean());
}

float SceneQuality::value(const Config& cfg) const {
  if (n_ == 0) return 1.0f;
  const double mean = weighted_mean();
  const auto cmin = static_cast<double>(cfg.cmin);
  const auto cmax = static_cast<double>(cfg.cmax);
  const auto cmean = static_cast<double>(cfg.cmean);
  const double csum = cmin + cmax + cmean;
  if (!(csum > 0.0)) return static_cast<float>(mean);
  const double v =
      (cmin * static_cast<double>(qmin_) + cmax * static_cast<double>(qmax_) + cmean * mean) / csum;
  return clamp01(static_cast<float>(v));
}

}  // namespace canopy::impostor
