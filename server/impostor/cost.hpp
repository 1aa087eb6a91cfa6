// impostor/cost.hpp — learned render costs, eq 5.6: phi_new = (1-k)*phi_old + k*t.
//
// Three learned quantities, all in milliseconds of GPU time (measure with timer queries, not
// CPU wall time around an asynchronous call):
//   bake_ms(model, lod)  rendering one impostor of the model at that LOD (the phi of the plan),
//   true_ms(model, lod)  drawing one instance as true geometry,
//   quad_ms()            drawing one impostor quad.
// Before the first sample a configured initial estimate is returned; the first sample replaces
// it outright (so a bad guess costs one frame), later samples follow the EMA. Samples that are
// negative or not finite are ignored.
// Does NOT: time anything itself. Thread-safety: not thread-safe; one owner (the planner).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "impostor/config.hpp"

namespace canopy::impostor {

// One EMA per quantity (eq 5.6).
struct LearnedCost {
  float value = 0.0f;
  std::uint32_t samples = 0;

  // phi_new = (1-k)*phi_old + k*t; the first sample is taken as is.
  void observe(float t_ms, float k);
  [[nodiscard]] float estimate(float initial) const { return samples ? value : initial; }
};

class CostModel {
 public:
  explicit CostModel(const Config& cfg = {});

  [[nodiscard]] float bake_ms(std::uint32_t model, int lod) const;
  [[nodiscard]] float true_ms(std::uint32_t model, int lod) const;
  [[nodiscard]] float quad_ms() const { return quad_.estimate(initial_quad_); }
  // true_ms(model, lod) only where something was measured: the true draw, or else a bake at
  // that LOD (the same geometry drawn into a texture, so a bound from above); never the
  // configured initial guess.
  [[nodiscard]] std::optional<float> measured_true_ms(std::uint32_t model, int lod) const;

  void observe_bake(std::uint32_t model, int lod, float ms);
  void observe_true(std::uint32_t model, int lod, float ms);  // one instance drawn true
  void observe_quads(std::uint32_t count, float total_ms);    // all quads of a frame

  static constexpr int kMaxLods = 8;

 private:
  struct PerModel {
    LearnedCost bake[kMaxLods];
    LearnedCost draw[kMaxLods];
  };
  const PerModel* find(std::uint32_t model) const;
  PerModel& at(std::uint32_t model);
  static int clamp_lod(int lod);

  float k_;
  float initial_bake_;
  float initial_true_;
  float initial_quad_;
  std::vector<PerModel> models_;  // indexed by model id (ids are small and dense)
  LearnedCost quad_;
};

}  // namespace canopy::impostor
