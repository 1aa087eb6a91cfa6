#include "mesh.hpp"

#include <utility>
#include <vector>

namespace canopy::gl {

GpuMesh::GpuMesh(const PrimitiveArrays& wood, const PrimitiveArrays& leaves, float height)
    : wood_count_(GLsizei(wood.index_count)), leaf_count_(GLsizei(leaves.index_count)),
      height_(height > 0 ? height : 1) {
  std::vector<VertexPN> verts(wood.vertices, wood.vertices + wood.vertex_count);
  verts.insert(verts.end(), leaves.vertices, leaves.vertices + leaves.vertex_count);
  std::vector<uint32_t> idx(wood.indices, wood.indices + wood.index_count);
  const auto base = uint32_t(wood.vertex_count);
  for (size_t i = 0; i < leaves.index_count; ++i) idx.push_back(leaves.indices[i] + base);

  glCreateBuffers(1, &vbo_);
  glNamedBufferStorage(vbo_, GLsizeiptr(verts.size() * sizeof(VertexPN)), verts.data(), 0);
  glCreateBuffers(1, &ibo_);
  glNamedBufferStorage(ibo_, GLsizeiptr(idx.size() * sizeof(uint32_t)), idx.data(), 0);
  glCreateVertexArrays(1, &vao_);
  glVertexArrayVertexBuffer(vao_, 0, vbo_, 0, sizeof(VertexPN));
  glVertexArrayElementBuffer(vao_, ibo_);
  glEnableVertexArrayAttrib(vao_, 0);
  glVertexArrayAttribFormat(vao_, 0, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(vao_, 0, 0);
  glEnableVertexArrayAttrib(vao_, 1);
  glVertexArrayAttribFormat(vao_, 1, 3, GL_FLOAT, GL_FALSE, 12);
  glVertexArrayAttribBinding(vao_, 1, 0);
  for (GLuint a = 2; a <= 3; ++a) {
    glEnableVertexArrayAttrib(vao_, a);
    glVertexArrayAttribFormat(vao_, a, 4, GL_FLOAT, GL_FALSE, (a - 2) * 16);
    glVertexArrayAttribBinding(vao_, a, 1);
  }
  glVertexArrayBindingDivisor(vao_, 1, 1);
}

void GpuMesh::bind_instances(GLuint buffer) const {
  glVertexArrayVertexBuffer(vao_, 1, buffer, 0, sizeof(InstanceGPU));
}

GpuMesh::GpuMesh(GpuMesh&& o) noexcept { *this = std::move(o); }

GpuMesh& GpuMesh::operator=(GpuMesh&& o) noexcept {
  if (this != &o) {
    release();
    std::swap(vao_, o.vao_);
    std::swap(vbo_, o.vbo_);
    std::swap(ibo_, o.ibo_);
    std::swap(wood_count_, o.wood_count_);
    std::swap(leaf_count_, o.leaf_count_);
    std::swap(height_, o.height_);
  }
  return *this;
}

GpuMesh::~GpuMesh() { release(); }

void GpuMesh::release() {
  if (vao_) glDeleteVertexArrays(1, &vao_);
  if (vbo_) glDeleteBuffers(1, &vbo_);
  if (ibo_) glDeleteBuffers(1, &ibo_);
  vao_ = vbo_ = ibo_ = 0;
}

}  // namespace canopy::gl
