#include "gpu_forest.hpp"

#include <cmath>

namespace canopy::engine {
namespace {

gl::PrimitiveArrays arrays_of(const treegen::Primitive& p) {
  static_assert(sizeof(treegen::Vertex) == sizeof(gl::VertexPN));
  return {reinterpret_cast<const gl::VertexPN*>(p.vertices.data()), p.vertices.size(),
          p.indices.data(), p.indices.size()};
}

}  // namespace

GpuForest::GpuForest(const Forest& forest) {
  for (const Model& m : forest.models()) {
    std::vector<gl::GpuMesh> lods;
    for (const treegen::Mesh& mesh : m.tree.lods)
      lods.emplace_back(arrays_of(mesh.wood), arrays_of(mesh.leaves), m.tree.bounds.height);
    meshes_.push_back(std::move(lods));
  }
  const auto& inst = forest.instances();
  instances_.reserve(inst.size());
  for (uint32_t i = 0; i < inst.size(); ++i) {
    const float yaw = glm::radians(inst[i].yaw_deg);
    instances_.push_back({inst[i].position.x, inst[i].position.y, inst[i].position.z,
                          inst[i].scale, std::cos(yaw), std::sin(yaw), Forest::tint_of(i), 1.0f});
    model_of_.push_back(inst[i].model);
  }
  const auto& layout = forest.layout();
  if (layout.terrain && layout.spec.terrain && layout.spec.terrain->draw) {
    const scene::TerrainMesh tm = layout.terrain->mesh();
    std::vector<gl::VertexPN> verts(tm.positions.size());
    for (size_t i = 0; i < verts.size(); ++i) {
      verts[i] = {{tm.positions[i].x, tm.positions[i].y, tm.positions[i].z},
                  {tm.normals[i].x, tm.normals[i].y, tm.normals[i].z}};
    }
    terrain_ = gl::GpuTerrain({verts, tm.indices});
    has_terrain_ = true;
  }
}

std::vector<gl::TreeBatch> GpuForest::coarsest_batches(
    std::span<const uint32_t> instances, std::vector<std::vector<gl::InstanceGPU>>& storage) const {
  storage.assign(meshes_.size(), {});
  for (uint32_t i : instances) storage[model_of_[i]].push_back(instances_[i]);
  std::vector<gl::TreeBatch> batches;
  for (size_t m = 0; m < meshes_.size(); ++m)
    if (!storage[m].empty()) batches.push_back({&meshes_[m].back(), storage[m]});
  return batches;
}

void GpuForest::visible_tiles(const scene::Frustum& frustum, std::vector<uint32_t>& out) const {
  out.clear();
  if (!has_terrain_) return;
  const std::vector<gl::GpuTerrain::Tile>& tiles = terrain_.tiles();
  for (uint32_t i = 0; i < tiles.size(); ++i)
    if (!scene::outside(frustum, scene::Aabb{tiles[i].lo, tiles[i].hi})) out.push_back(i);
}

}  // namespace canopy::engine
