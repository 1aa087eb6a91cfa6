// canopy::gl::GpuMesh — one tree model LOD on the GPU (wood + leaves in one VAO).
// Render thread only. Vertex layout: position.xyz, normal.xyz (24 bytes), 32-bit indices.
// Instance attributes (see InstanceGPU) come from a buffer bound per draw by ForestRenderer.
#pragma once

#include <epoxy/gl.h>

#include <cstddef>
#include <cstdint>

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
  float tint, alpha;          // albedo multiplier; alpha for cross-fades (1 = opaque; negative:
                              // the outgoing side, on the complementary pixels: kScreenDoorGlsl)
};
static_assert(sizeof(InstanceGPU) == 32);

struct PrimitiveArrays {
  const VertexPN* vertices = nullptr;
  size_t vertex_count = 0;
  const uint32_t* indices = nullptr;
  size_t index_count = 0;
};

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
  // Binds `instances` (InstanceGPU array) as attributes 2..3 with divisor 1.
  void bind_instances(GLuint buffer) const;

 private:
  void release();
  GLuint vao_ = 0, vbo_ = 0, ibo_ = 0;
  GLsizei wood_count_ = 0, leaf_count_ = 0;
  float height_ = 1;
};

}  // namespace canopy::gl
