// Tree placement: Poisson-disk sampling with a minimum spacing per species, seeded with our
// own PRNG (rng.hpp), so the same inputs give the same forest on every machine.
//
// HOW  Species are placed one after another, widest spacing first, against everything
// placed so far; two trees of species a and b stay at least (s_a + s_b) / 2 apart. Each
// species first throws random darts (uniform over the area); if that does not reach its
// count, Bridson's algorithm fills the remaining gaps to a maximal set and a seeded random
// subset of exactly `count` points is kept. If even the maximal set is too small, the
// spacing shrinks by 10 % and the species is retried (reported in SpeciesPlacement).
// When the total demand sum(count * s^2) exceeds 0.55 of the area (random packings jam at
// about 0.65-0.7 / s^2), all spacings shrink up front by the same factor.
// Spacing s = min_spacing if given, else spacing_factor * radius * mean scale.
// Each instance gets yaw uniform in [0, 360), scale uniform in [min, max] and y = ground
// height at the trunk; its upright bounding cylinder spans [y, y + height * scale].
// Model bounds are per species, index-aligned; the model is assumed to span y in
// [0, height] and lie within `radius` of its trunk axis.
// DOES NOT: avoid steep slopes, cluster species in groves. THREADS: pure functions.
#pragma once

#include <cstdint>
#include <functional>
#include <glm/glm.hpp>
#include <vector>

#include "scene/bounds.hpp"
#include "scene/scene.hpp"

namespace canopy::scene {

struct ModelBounds {
  float radius = 0.0f;  // horizontal, around the trunk axis, metres
  float height = 0.0f;  // from the trunk base, metres
};

struct Instance {
  std::uint32_t model = 0;   // species index
  glm::vec3 position{0.0f};  // trunk base
  float yaw_deg = 0.0f;
  float scale = 1.0f;
};

struct PlacementConfig {
  float spacing_factor = 0.0f;  // 0: 1.0 (spacing = one crown radius: crowns overlap a bit)
  int candidates = 0;           // Bridson candidates per active point; 0: 30
  int darts_per_tree = 0;       // dart budget = darts_per_tree * count + 1000; 0: 30
};

struct SpeciesPlacement {
  float requested_spacing = 0.0f;
  float spacing = 0.0f;  // used; < requested when the area was too small
  bool shrunk = false;
  bool bridson = false;  // darts alone did not reach the count; Bridson filled the gaps
};

struct Placement {
  std::vector<Instance> instances;  // grouped by species, in species order
  std::vector<Cylinder> cylinders;  // index-aligned with instances
  std::vector<SpeciesPlacement> species;
  bool shrunk() const;
};

using GroundFn = std::function<float(float x, float z)>;  // empty: flat ground y = 0

float species_spacing(const SpeciesSpec& s, const ModelBounds& b, const PlacementConfig& c = {});

// The area used when the scene declares no terrain: a square centred on the origin with
// side sqrt(2 * sum(count_k * spacing_k^2)) (about half the densest packing), at least 10 m.
Area auto_area(const std::vector<SpeciesSpec>& species, const std::vector<ModelBounds>& bounds,
               const PlacementConfig& c = {});

Cylinder cylinder_of(const Instance& i, const ModelBounds& b);

// bounds.size() must equal species.size() (else an empty Placement is returned).
Placement place_trees(const std::vector<SpeciesSpec>& species,
                      const std::vector<ModelBounds>& bounds, const Area& area,
                      const GroundFn& ground, std::uint64_t seed, const PlacementConfig& c = {});

}  // namespace canopy::scene
