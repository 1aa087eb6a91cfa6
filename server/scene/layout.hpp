// Layout: a validated SceneSpec turned into a world: optional terrain, the placed
// instances with their bounding cylinders, k-means clusters, the area, and the spawn camera.
// USAGE  auto layout = build_layout(spec, bounds);  // bounds[i] = treegen model bounds of species
// i
//        Culler culler(layout.placement.cylinders, layout.clusters);  // after layout stops moving
// Seeds: placement uses spec.seed (+ each species' seed), clustering spec.seed, terrain its own.
// DOES NOT: build models or draw. THREADS: pure; the Layout is a plain value.
#pragma once

#include <optional>
#include <vector>

#include "scene/cluster.hpp"
#include "scene/paths.hpp"
#include "scene/placement.hpp"
#include "scene/scene.hpp"
#include "scene/terrain.hpp"

namespace canopy::scene {

struct LayoutConfig {
  TerrainConfig terrain;
  PlacementConfig placement;
  std::uint32_t clusters = 0;  // k; 0: round(sqrt(n))
};

struct Layout {
  SceneSpec spec;
  std::vector<ModelBounds> bounds;
  std::optional<Terrain> terrain;  // only when the scene declares one
  Area area;                       // where trees stand (terrain area or auto_area())
  Placement placement;
  Clustering clusters;

  const Terrain* terrain_ptr() const { return terrain ? &*terrain : nullptr; }
  float ground(float x, float z) const { return terrain ? terrain->height(x, z) : 0.0f; }
  // spec.camera.spawn, else at the +z edge of the area, 6 m above ground, looking toward -z.
  Camera spawn() const;
};

// bounds.size() must equal spec.species.size() (else the layout has no instances).
Layout build_layout(const SceneSpec& spec, const std::vector<ModelBounds>& bounds,
                    const LayoutConfig& config = {});

// make_path() on the layout's area and terrain; "" means the scene's camera.path or "flythrough".
PathResult make_path(const std::string& name_or_file, const Layout& layout, std::uint64_t seed);

}  // namespace canopy::scene
