// canopy::gl::GpuMesh — one tree model LOD on the GPU (wood + leaves in one VAO).
// Render thread only. Vertex layout: position.xyz, normal.xyz (24 bytes), 32-bit indices.
// Instance attributes (see InstanceGPU) come from a buffer bound per draw by ForestRenderer.
// Each primitive's triangles are stored in spatial chunks (chunk_triangles, pure CPU), so a
// tree the view frustum cuts through is drawn without the chunks wholly outside it.
#pragma once

#include <epoxy/gl.h>

#include <cstddef>
#include <cstdint>
#include <glm/vec3.hpp>
#include <span>
#include <vector>

namespace canopy::gl {

struct VertexPN {
  float position[3];
  float normal[3];
};
static_assert(sizeof(VertexPN) == 24);

// Per-instance data for trees and impostors (32 bytes, std430-friendly).
struct InstanceGPU {
  float x, y, z, scale;       // trunk base in world space, uniform scale
  float cos_yaw, sin_yaw;     // rotation about +Y
  float tint, alpha;          // albedo multiplier; alpha for cross-fades (1 = opaque)
};
static_assert(sizeof(InstanceGPU) == 32);

struct PrimitiveArrays {
  const VertexPN* vertices = nullptr;
  size_t vertex_count = 0;
  const uint32_t* indices = nullptr;
  size_t index_count = 0;
};

// A run of one primitive's triangles (indices [first, first + count) of its index array) and
// the model-space box of their vertices.
struct MeshChunk {
  uint32_t first = 0;
  uint32_t count = 0;  // indices (3 per triangle)
  glm::vec3 lo{0.0f}, hi{0.0f};
};

// Pure: reorders the triangle list `indices` (into `vertices`) by the cell of a
// grid x grid x grid lattice over the vertices' box that each triangle's centroid falls in
// (stable: a cell keeps the triangles' order) and returns the non-empty cells as chunks, in
// index order. grid is clamped to [1, 16]; an index past `vertices` or a partial last
// triangle is dropped (so the result is always drawable).
std::vector<MeshChunk> chunk_triangles(std::span<const VertexPN> vertices,
                                       std::vector<uint32_t>& indices, int grid);

class GpuMesh {
 public:
  GpuMesh() = default;
  GpuMesh(const PrimitiveArrays& wood, const PrimitiveArrays& leaves, float height);
  GpuMesh(GpuMesh&&) noexcept;
  GpuMesh& operator=(GpuMesh&&) noexcept;
  GpuMesh(const GpuMesh&) = delete;
  GpuMesh& operator=(const GpuMesh&) = delete;
  ~GpuMesh();

  GLuint vao() const { return vao_; }
  // Index ranges inside the shared index buffer.
  GLsizei wood_count() const { return wood_count_; }
  GLsizei leaf_count() const { return leaf_count_; }
  size_t leaf_offset_bytes() const { return size_t(wood_count_) * sizeof(uint32_t); }
  size_t triangles() const { return size_t(wood_count_ + leaf_count_) / 3; }
  float height() const { return height_; }  // model-space tree height (for shading)
  // Chunks of each primitive; `first` counts from the start of the shared index buffer.
  std::span<const MeshChunk> wood_chunks() const { return wood_chunks_; }
  std::span<const MeshChunk> leaf_chunks() const { return leaf_chunks_; }
  // Model-space box of every vertex.
  glm::vec3 box_lo() const { return lo_; }
  glm::vec3 box_hi() const { return hi_; }
  static constexpr int kChunkGrid = 4;  // 4x4x4 cells (measured: a cut tree loses most of its
                                        // off-screen triangles at 4, few more at 8)
  // Binds `instances` (InstanceGPU array) as attributes 2..3 with divisor 1.
  void bind_instances(GLuint buffer) const;

 private:
  void release();
  GLuint vao_ = 0, vbo_ = 0, ibo_ = 0;
  GLsizei wood_count_ = 0, leaf_count_ = 0;
  float height_ = 1;
  std::vector<MeshChunk> wood_chunks_, leaf_chunks_;
  glm::vec3 lo_{0.0f}, hi_{0.0f};
};

}  // namespace canopy::gl
