#include "impostor/cost.hpp"

#include <algorithm>
#include <cmath>

namespace canopy::impostor {
namespace {
constexpr std::uint32_t kMaxModels = 1u << 20;  // a guard against a garbage model id
}

void LearnedCost::observe(float t_ms, float k) {
  if (!std::isfinite(t_ms) || t_ms < 0.0f) return;
  value = samples == 0 ? t_ms : (1.0f - k) * value + k * t_ms;
  if (samples < 0xFFFFFFFFu) ++samples;
}

CostModel::CostModel(const Config& cfg) {
  const Config r = cfg.resolved();
  k_ = r.cost_ema_k;
  initial_bake_ = r.initial_bake_ms;
  initial_true_ = r.initial_true_ms;
  initial_quad_ = r.initial_quad_ms;
}

int CostModel::clamp_lod(int lod) {
  return std::clamp(lod, 0, kMaxLods - 1);
}

const CostModel::PerModel* CostModel::find(std::uint32_t model) const {
  return model < models_.size() ? &models_[model] : nullptr;
}

CostModel::PerModel& CostModel::at(std::uint32_t model) {
  model = std::min(model, kMaxModels - 1);
  if (model >= models_.size()) models_.resize(model + 1);
  return models_[model];
}

float CostModel::bake_ms(std::uint32_t model, int lod) const {
  const PerModel* m = find(model);
  return m ? m->bake[clamp_lod(lod)].estimate(initial_bake_) : initial_bake_;
}

float CostModel::true_ms(std::uint32_t model, int lod) const {
  const PerModel* m = find(model);
  return m ? m->draw[clamp_lod(lod)].estimate(initial_true_) : initial_true_;
}

std::optional<float> CostModel::measured_true_ms(std::uint32_t model, int lod) const {
  const PerModel* m = find(model);
  if (!m) return std::nullopt;
  const int l = clamp_lod(lod);
  if (m->draw[l].samples > 0) return m->draw[l].value;
  if (m->bake[l].samples > 0) return m->bake[l].value;
  return std::nullopt;
}

void CostModel::observe_bake(std::uint32_t model, int lod, float ms) {
  at(model).bake[clamp_lod(lod)].observe(ms, k_);
}

void CostModel::observe_true(std::uint32_t model, int lod, float ms) {
  at(model).draw[clamp_lod(lod)].observe(ms, k_);
}

void CostModel::observe_quads(std::uint32_t count, float total_ms) {
  if (count == 0) return;
  quad_.observe(total_ms / static_cast<float>(count), k_);
}

}  // namespace canopy::impostor
