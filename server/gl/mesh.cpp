#include "mesh.hpp"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>
#include <utility>

namespace canopy::gl {

std::vector<MeshChunk> chunk_triangles(std::span<const VertexPN> vertices,
                                       std::vector<uint32_t>& indices, int grid) {
  grid = std::clamp(grid, 1, 16);
  const auto pos = [&](uint32_t i) {
    const float* p = vertices[i].position;
    return glm::vec3(p[0], p[1], p[2]);
  };
  std::vector<uint32_t> tris;  // first index of each kept triangle
  tris.reserve(indices.size() / 3);
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (size_t t = 0; t + 3 <= indices.size(); t += 3) {
    if (indices[t] >= vertices.size() || indices[t + 1] >= vertices.size() ||
        indices[t + 2] >= vertices.size())
      continue;
    tris.push_back(uint32_t(t));
    for (size_t k = 0; k < 3; ++k) {
      lo = glm::min(lo, pos(indices[t + k]));
      hi = glm::max(hi, pos(indices[t + k]));
    }
  }
  // Cell of each triangle's centroid (a flat box side puts everything in cell 0 along it).
  const glm::vec3 extent = hi - lo;
  const auto axis_cell = [&](float v, float l, float e) {
    if (!(e > 0.0f)) return 0;
    return std::clamp(int(std::floor((v - l) / e * float(grid))), 0, grid - 1);
  };
  std::vector<std::pair<uint32_t, uint32_t>> keyed;  // (cell, triangle's first index)
  keyed.reserve(tris.size());
  for (const uint32_t t : tris) {
    const glm::vec3 c = (pos(indices[t]) + pos(indices[t + 1]) + pos(indices[t + 2])) / 3.0f;
    const int cell =
        (axis_cell(c.x, lo.x, extent.x) * grid + axis_cell(c.y, lo.y, extent.y)) * grid +
        axis_cell(c.z, lo.z, extent.z);
    keyed.emplace_back(uint32_t(cell), t);
  }
  std::stable_sort(keyed.begin(), keyed.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<uint32_t> sorted;
  sorted.reserve(keyed.size() * 3);
  std::vector<MeshChunk> chunks;
  for (size_t i = 0; i < keyed.size(); ++i) {
    if (i == 0 || keyed[i].first != keyed[i - 1].first) {
      MeshChunk c;
      c.first = uint32_t(sorted.size());
      c.lo = glm::vec3(INFINITY);
      c.hi = glm::vec3(-INFINITY);
      chunks.push_back(c);
    }
    MeshChunk& c = chunks.back();
    for (uint32_t k = 0; k < 3; ++k) {
      const uint32_t v = indices[keyed[i].second + k];
      sorted.push_back(v);
      c.lo = glm::min(c.lo, pos(v));
      c.hi = glm::max(c.hi, pos(v));
    }
    c.count += 3;
  }
  indices = std::move(sorted);
  return chunks;
}

GpuMesh::GpuMesh(const PrimitiveArrays& wood, const PrimitiveArrays& leaves, float height)
    : height_(height > 0 ? height : 1) {
  std::vector<VertexPN> verts(wood.vertices, wood.vertices + wood.vertex_count);
  verts.insert(verts.end(), leaves.vertices, leaves.vertices + leaves.vertex_count);
  std::vector<uint32_t> idx(wood.indices, wood.indices + wood.index_count);
  wood_chunks_ = chunk_triangles(std::span(wood.vertices, wood.vertex_count), idx, kChunkGrid);
  wood_count_ = GLsizei(idx.size());
  std::vector<uint32_t> leaf_idx(leaves.indices, leaves.indices + leaves.index_count);
  leaf_chunks_ =
      chunk_triangles(std::span(leaves.vertices, leaves.vertex_count), leaf_idx, kChunkGrid);
  leaf_count_ = GLsizei(leaf_idx.size());
  const auto base = uint32_t(wood.vertex_count);
  for (const uint32_t i : leaf_idx) idx.push_back(i + base);
  for (MeshChunk& c : leaf_chunks_) c.first += uint32_t(wood_count_);
  lo_ = glm::vec3(INFINITY);
  hi_ = glm::vec3(-INFINITY);
  for (const VertexPN& v : verts) {
    lo_ = glm::min(lo_, glm::vec3(v.position[0], v.position[1], v.position[2]));
    hi_ = glm::max(hi_, glm::vec3(v.position[0], v.position[1], v.position[2]));
  }
  if (verts.empty()) lo_ = hi_ = glm::vec3(0.0f);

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
    std::swap(wood_chunks_, o.wood_chunks_);
    std::swap(leaf_chunks_, o.leaf_chunks_);
    std::swap(lo_, o.lo_);
    std::swap(hi_, o.hi_);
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
