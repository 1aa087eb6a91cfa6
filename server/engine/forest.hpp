// canopy::engine::Forest — a scene file made real: models, instances, clusters, terrain.
//
// PURPOSE
//   Builds exactly what a scene declares and nothing else: one treegen model (with its LODs)
//   per species, the placed instances with their bounding cylinders, k-means clusters for
//   culling, and the terrain heightfield only if the scene has one. CPU only; the GPU copies
//   live in GpuForest (gpu_forest.hpp).
// USAGE
//   std::string err;
//   auto forest = Forest::load("server/scenes/default.json", err);   // or Forest::from_spec
//   if (!forest) { fprintf(stderr, "%s\n", err.c_str()); return 1; }
//   forest->visible(scene::Frustum::from_camera(camera, aspect, kNearPlane, kFarPlane), ids);
// DOES NOT
//   Touch GL, decide impostors, or change after construction (it is immutable).
// THREADING
//   Immutable once built: const methods may be called from any thread at once.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "scene/culling.hpp"
#include "scene/layout.hpp"
#include "scene/scene.hpp"
#include "treegen/treegen.hpp"

namespace canopy::engine {

inline constexpr float kNearPlane = 0.1f;
inline constexpr float kFarPlane = 5000.0f;
// Tree shadows on the ground (scene terrain.shadows): texels per side of the coverage texture
// over the whole terrain; 1024 over the default forest's 180 m is about 18 cm per texel.
inline constexpr int kGroundShadowTexels = 1024;

struct Model {
  std::string species;  // the scene's species name
  treegen::Tree tree;   // lods[0] finest
  std::vector<float> lod_quality;  // per LOD: triangles(lod) / triangles(0), in (0,1]
  std::vector<glm::vec3> hull;     // support points of LOD0 (impostor frusta are fitted to them)
};

// Up to `directions` support points of `points` (the farthest point along each of a spread of
// directions): a small set whose convex hull approximates the points' hull from the inside;
// the error is under 1 % of the extent for 256 directions.
std::vector<glm::vec3> support_points(std::span<const glm::vec3> points, int directions = 256);

class Forest {
 public:
  static std::unique_ptr<Forest> load(const std::string& scene_path, std::string& error);
  static std::unique_ptr<Forest> from_text(const std::string& scene_json, std::string& error);
  static std::unique_ptr<Forest> from_spec(const scene::SceneSpec& spec, std::string& error);

  const scene::SceneSpec& spec() const { return layout_.spec; }
  const scene::Layout& layout() const { return layout_; }
  const std::vector<Model>& models() const { return models_; }
  const std::vector<scene::Instance>& instances() const { return layout_.placement.instances; }
  const std::vector<scene::Cylinder>& cylinders() const { return layout_.placement.cylinders; }
  size_t triangles_per_model_mean() const;
  // Visible instance indices (ascending), conservative culling through the clusters.
  void visible(const scene::Frustum& frustum, std::vector<uint32_t>& out) const;
  // Per-instance albedo tint in [0.85, 1.15], a fixed hash of the instance index.
  static float tint_of(uint32_t instance);

 private:
  Forest() = default;
  scene::Layout layout_;
  std::vector<Model> models_;
  std::unique_ptr<scene::Culler> culler_;
};

}  // namespace canopy::engine
