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

}  // namespace canopy::engine
