// canopy::engine::GpuForest — the GPU copies of a Forest: one GpuMesh per model LOD, the
// per-instance attributes, and the terrain mesh if the scene draws one. Render thread only.
#pragma once

#include <span>
#include <vector>

#include "engine/forest.hpp"
#include "gl/mesh.hpp"
#include "gl/renderer.hpp"
#include "scene/culling.hpp"

namespace canopy::engine {

class GpuForest {
 public:
  explicit GpuForest(const Forest& forest);
  const gl::GpuMesh& mesh(uint32_t model, int lod) const { return meshes_[model][size_t(lod)]; }
  int lod_count(uint32_t model) const { return int(meshes_[model].size()); }
  const gl::InstanceGPU& instance(uint32_t i) const { return instances_[i]; }
  const gl::GpuTerrain* terrain() const { return has_terrain_ ? &terrain_ : nullptr; }
  gl::GpuTerrain* terrain() { return has_terrain_ ? &terrain_ : nullptr; }
  size_t model_count() const { return meshes_.size(); }
  // The terrain tiles not wholly outside the frustum (indices into terrain()->tiles(),
  // ascending); none without a terrain. Conservative like the tree culling: a tile is dropped
  // only when its box lies behind one plane.
  void visible_tiles(const scene::Frustum& frustum, std::vector<uint32_t>& out) const;
  // The given instances at their model's coarsest LOD, one batch per model that has any; the
  // instances are copied into `storage`, which must outlive the batches.
  std::vector<gl::TreeBatch> coarsest_batches(
      std::span<const uint32_t> instances,
      std::vector<std::vector<gl::InstanceGPU>>& storage) const;

 private:
  std::vector<std::vector<gl::GpuMesh>> meshes_;  // [model][lod]
  std::vector<gl::InstanceGPU> instances_;
  std::vector<uint32_t> model_of_;  // per instance
  gl::GpuTerrain terrain_;
  bool has_terrain_ = false;
};

}  // namespace canopy::engine
