#include "renderer.hpp"

#include <glm/gtc/type_ptr.hpp>
#include <utility>
#include <vector>

namespace canopy::gl {
namespace {

// The trees' lighting (their vertex shader; bakes use it too): sun straight from above +
// hemispheric ambient + a height term that darkens the inside/bottom of the crown. Everything
// depends on model-space data or n.y only, so it is invariant under yaw (impostors stay valid
// across instances).
constexpr const char* kLighting = R"(
vec3 shade(vec3 albedo, vec3 n, float rel_height) {
  float sun = max(n.y, 0.0);
  float hemi = 0.5 + 0.5 * n.y;
  float ao = mix(0.55, 1.0, clamp(rel_height, 0.0, 1.0));
  return albedo * ao * (0.50 * hemi + 0.70 * sun + 0.12);
}
float hash13(vec3 p) {
  p = fract(p * 0.1031);
  p += dot(p, p.zyx + 31.32);
  return fract((p.x + p.y) * p.z);
}
)";

// The lighting is worked out per vertex (it is diffuse only, so it varies slowly across a leaf
// or a branch's facet), both sides of it for leaves, and the fragment shader picks a side: on
// llvmpipe per-pixel lighting and the leaf hash were about 15 % of the time of drawing the
// near, large trees true.
constexpr const char* kTreeVertexHead = "#version 450 core\n";  // then kLighting
constexpr const char* kTreeVertex = R"(
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 i_pos_scale;
layout(location = 3) in vec4 i_rot_tint;
uniform mat4 u_view_proj;
uniform float u_height;
uniform vec3 u_albedo;
uniform int u_leaves;
out vec3 v_front;  // lit colour of the side the normal points to
out vec3 v_back;   // leaves: the other side (normal flipped)
// Per instance or per leaf, so flat: llvmpipe would interpolate them for every pixel.
flat out float v_alpha;
flat out float v_leaf;  // leaves: this leaf's brightness variation
void main() {
  v_alpha = i_rot_tint.w;
  float c = i_rot_tint.x, s = i_rot_tint.y;
  // Rotation about +Y by yaw (counter-clockwise seen from above).
  vec3 p = vec3(c * a_pos.x + s * a_pos.z, a_pos.y, -s * a_pos.x + c * a_pos.z);
  vec3 n = normalize(vec3(c * a_normal.x + s * a_normal.z, a_normal.y,
                          -s * a_normal.x + c * a_normal.z));
  vec3 world = i_pos_scale.xyz + p * i_pos_scale.w;
  float rel_height = a_pos.y / u_height;
  vec3 albedo = u_albedo * i_rot_tint.z;
  v_front = shade(albedo, n, rel_height);
  v_back = u_leaves == 1 ? shade(albedo, -n, rel_height) : v_front;
  v_leaf = u_leaves == 1 ? 0.8 + 0.4 * hash13(floor(a_pos * 4.0)) : 1.0;
  gl_Position = u_view_proj * vec4(world, 1.0);
})";

constexpr const char* kTreeFragmentHead = R"(#version 450 core
in vec3 v_front;
in vec3 v_back;
flat in float v_alpha;
flat in float v_leaf;
out vec4 o_colour;
)";

constexpr const char* kTreeFragmentMain = R"(
void main() {
  // Cross-fades of opaque geometry: screen-door transparency (interleaved gradient noise).
  // The sign of v_alpha picks the noise (fade_noise): the outgoing side takes the complement.
  if (abs(v_alpha) < 0.999) {
    if (fade_noise(v_alpha) >= abs(v_alpha)) discard;
  }
  o_colour = vec4((gl_FrontFacing ? v_front : v_back) * v_leaf, 1.0);
})";

constexpr const char* kTerrainVertex = R"(#version 450 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_view_proj;
uniform vec2 u_shadow_scale;  // 1 / metres covered by the shadow texture (0: none)
uniform vec3 u_eye;
out vec3 v_normal;
out vec2 v_shadow_uv;
out float v_shadow_lod;
void main() {
  v_normal = a_normal;
  v_shadow_uv = a_pos.xz * u_shadow_scale + 0.5;
  // Mip level from distance (one level per doubling beyond 20 m, at least 1): explicit, so the
  // fragment shader reads one bilinear level without derivatives (trilinear with derivatives
  // cost about 0.5 ms per 800x600 frame of ground on llvmpipe, this about nothing).
  v_shadow_lod = clamp(log2(max(length(a_pos - u_eye), 1.0) / 20.0) + 1.0, 1.0, 6.0);
  gl_Position = u_view_proj * vec4(a_pos, 1.0);
})";

constexpr const char* kTerrainFragment = R"(#version 450 core
in vec3 v_normal;
in vec2 v_shadow_uv;
in float v_shadow_lod;
uniform sampler2D u_shadow;
uniform int u_has_shadow;
out vec4 o_colour;
void main() {
  vec3 n = normalize(v_normal);
  vec3 ground = vec3(0.30, 0.27, 0.17);
  // Under a crown the direct light (0.6 n.y) is blocked by the covered fraction; sky light stays.
  float lit = u_has_shadow == 1 ? 1.0 - 0.85 * textureLod(u_shadow, v_shadow_uv, v_shadow_lod).a : 1.0;
  o_colour = vec4(ground * (0.45 + 0.6 * max(n.y, 0.0) * lit), 1.0);
})";

}  // namespace

GpuTerrain::GpuTerrain(const TerrainArrays& a) : count_(GLsizei(a.indices.size() / 3 * 3)) {
  // Group the triangles by tile (counting sort on the centroid's cell), so each tile is one
  // contiguous index range with its own box.
  const auto pos = [&](uint32_t i) {
    const float* p = a.vertices[i].position;
    return glm::vec3(p[0], p[1], p[2]);
  };
  glm::vec2 lo(1e30f), hi(-1e30f);
  for (const VertexPN& v : a.vertices) {
    lo = glm::min(lo, glm::vec2(v.position[0], v.position[2]));
    hi = glm::max(hi, glm::vec2(v.position[0], v.position[2]));
  }
  const glm::vec2 extent = glm::max(hi - lo, glm::vec2(1e-6f));
  const size_t tris = size_t(count_) / 3;
  std::vector<int> tile_of(tris);
  std::vector<GLsizei> per_tile(size_t(kTiles * kTiles), 0);
  for (size_t t = 0; t < tris; ++t) {
    glm::vec2 c(0.0f);
    for (int k = 0; k < 3; ++k) {
      const glm::vec3 p = pos(a.indices[3 * t + size_t(k)]);
      c += glm::vec2(p.x, p.z) / 3.0f;
    }
    const glm::ivec2 cell =
        glm::clamp(glm::ivec2((c - lo) / extent * float(kTiles)), 0, kTiles - 1);
    tile_of[t] = cell.y * kTiles + cell.x;
    per_tile[size_t(tile_of[t])] += 3;
  }
  tiles_.resize(per_tile.size());
  GLsizei first = 0;
  for (size_t i = 0; i < tiles_.size(); ++i) {
    tiles_[i] = {glm::vec3(1e30f), glm::vec3(-1e30f), first, 0};
    first += per_tile[i];
  }
  std::vector<uint32_t> sorted(static_cast<size_t>(count_));
  for (size_t t = 0; t < tris; ++t) {
    Tile& tile = tiles_[size_t(tile_of[t])];
    for (int k = 0; k < 3; ++k) {
      const uint32_t idx = a.indices[3 * t + size_t(k)];
      sorted[size_t(tile.first + tile.count++)] = idx;
      tile.lo = glm::min(tile.lo, pos(idx));
      tile.hi = glm::max(tile.hi, pos(idx));
    }
  }
  std::erase_if(tiles_, [](const Tile& t) { return t.count == 0; });

  glCreateBuffers(1, &vbo_);
  glNamedBufferStorage(vbo_, GLsizeiptr(a.vertices.size_bytes()), a.vertices.data(), 0);
  glCreateBuffers(1, &ibo_);
  glNamedBufferStorage(ibo_, GLsizeiptr(sorted.size() * sizeof(uint32_t)), sorted.data(), 0);
  glCreateVertexArrays(1, &vao_);
  glVertexArrayVertexBuffer(vao_, 0, vbo_, 0, sizeof(VertexPN));
  glVertexArrayElementBuffer(vao_, ibo_);
  for (GLuint attr = 0; attr < 2; ++attr) {
    glEnableVertexArrayAttrib(vao_, attr);
    glVertexArrayAttribFormat(vao_, attr, 3, GL_FLOAT, GL_FALSE, attr * 12);
    glVertexArrayAttribBinding(vao_, attr, 0);
  }
}

GpuTerrain::GpuTerrain(GpuTerrain&& o) noexcept { *this = std::move(o); }
GpuTerrain& GpuTerrain::operator=(GpuTerrain&& o) noexcept {
  if (this != &o) {
    release();
    std::swap(vao_, o.vao_);
    std::swap(vbo_, o.vbo_);
    std::swap(ibo_, o.ibo_);
    std::swap(count_, o.count_);
    std::swap(tiles_, o.tiles_);
    std::swap(shadow_, o.shadow_);
    std::swap(shadow_size_, o.shadow_size_);
  }
  return *this;
}
GpuTerrain::~GpuTerrain() { release(); }
void GpuTerrain::release() {
  if (vao_) glDeleteVertexArrays(1, &vao_);
  if (vbo_) glDeleteBuffers(1, &vbo_);
  if (ibo_) glDeleteBuffers(1, &ibo_);
  if (shadow_) glDeleteTextures(1, &shadow_);
  vao_ = vbo_ = ibo_ = shadow_ = 0;
  tiles_.clear();
}

ForestRenderer::~ForestRenderer() {
  if (tree_prog_) glDeleteProgram(tree_prog_);
  if (terrain_prog_) glDeleteProgram(terrain_prog_);
  if (instance_buf_) glDeleteBuffers(1, &instance_buf_);
}

bool ForestRenderer::init(std::string& error) {
  const std::string vert = std::string(kTreeVertexHead) + kLighting + kTreeVertex;
  const std::string frag = std::string(kTreeFragmentHead) + kScreenDoorGlsl + kTreeFragmentMain;
  tree_prog_ = build_program(vert.c_str(), frag.c_str(), error);
  if (!tree_prog_) return false;
  terrain_prog_ = build_program(kTerrainVertex, kTerrainFragment, error);
  return terrain_prog_ != 0;
}

void ForestRenderer::begin(const Framebuffer& fb, const glm::mat4& view, const glm::mat4& proj,
                           bool transparent) {
  begin_target(fb.fbo(), fb.width(), fb.height(), view, proj, transparent);
}

void ForestRenderer::begin_target(GLuint fbo, int width, int height, const glm::mat4& view,
                                  const glm::mat4& proj, bool transparent, int x, int y) {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glViewport(x, y, width, height);
  if (transparent) glClearColor(0, 0, 0, 0);
  else glClearColor(kSkyColour.r, kSkyColour.g, kSkyColour.b, 1.0f);
  glDepthMask(GL_TRUE);
  glEnable(GL_SCISSOR_TEST);  // the clear is limited to the rectangle; drawing by the viewport
  glScissor(x, y, width, height);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glDisable(GL_SCISSOR_TEST);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_BLEND);
  view_proj_ = proj * view;
  eye_ = glm::vec3(glm::inverse(view)[3]);
  triangles_ = 0;
  terrain_triangles_ = 0;
}

void ForestRenderer::draw_terrain(const GpuTerrain& terrain, std::span<const std::uint32_t> tiles) {
  if (!terrain.vao()) return;
  glUseProgram(terrain_prog_);
  glUniformMatrix4fv(glGetUniformLocation(terrain_prog_, "u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(view_proj_));
  const bool shadow = terrain.shadow() != 0;
  const glm::vec2 scale = shadow ? 1.0f / terrain.shadow_size() : glm::vec2(0.0f);
  glUniform2f(glGetUniformLocation(terrain_prog_, "u_shadow_scale"), scale.x, scale.y);
  glUniform1i(glGetUniformLocation(terrain_prog_, "u_has_shadow"), shadow ? 1 : 0);
  glUniform1i(glGetUniformLocation(terrain_prog_, "u_shadow"), 1);
  glUniform3fv(glGetUniformLocation(terrain_prog_, "u_eye"), 1, glm::value_ptr(eye_));
  if (shadow) glBindTextureUnit(1, terrain.shadow());
  // Neighbouring tiles are merged into one range.
  tile_first_.clear();
  tile_count_.clear();
  GLsizei run_end = -1;  // index just past the current range
  for (const std::uint32_t i : tiles) {
    if (i >= terrain.tiles().size()) continue;
    const GpuTerrain::Tile& t = terrain.tiles()[i];
    if (t.first == run_end) {
      tile_count_.back() += t.count;
    } else {
      tile_first_.push_back(reinterpret_cast<const void*>(size_t(t.first) * sizeof(uint32_t)));
      tile_count_.push_back(t.count);
    }
    run_end = t.first + t.count;
    terrain_triangles_ += size_t(t.count) / 3;
    triangles_ += size_t(t.count) / 3;
  }
  if (tile_count_.empty()) return;
  glEnable(GL_CULL_FACE);
  glBindVertexArray(terrain.vao());
  glMultiDrawElements(GL_TRIANGLES, tile_count_.data(), GL_UNSIGNED_INT, tile_first_.data(),
                      GLsizei(tile_count_.size()));
}

void ForestRenderer::draw_trees(std::span<const TreeBatch> batches) {
  staging_.clear();
  for (const TreeBatch& b : batches) staging_.insert(staging_.end(), b.instances.begin(), b.instances.end());
  if (staging_.empty()) return;
  if (staging_.size() > instance_cap_) {
    if (instance_buf_) glDeleteBuffers(1, &instance_buf_);
    instance_cap_ = staging_.size() * 2;
    glCreateBuffers(1, &instance_buf_);
    glNamedBufferStorage(instance_buf_, GLsizeiptr(instance_cap_ * sizeof(InstanceGPU)), nullptr,
                         GL_DYNAMIC_STORAGE_BIT);
  }
  glNamedBufferSubData(instance_buf_, 0, GLsizeiptr(staging_.size() * sizeof(InstanceGPU)),
                       staging_.data());
  glUseProgram(tree_prog_);
  glUniformMatrix4fv(glGetUniformLocation(tree_prog_, "u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(view_proj_));
  const GLint u_albedo = glGetUniformLocation(tree_prog_, "u_albedo");
  const GLint u_leaves = glGetUniformLocation(tree_prog_, "u_leaves");
  const GLint u_height = glGetUniformLocation(tree_prog_, "u_height");
  GLuint base = 0;
  for (const TreeBatch& b : batches) {
    const auto n = GLsizei(b.instances.size());
    if (n == 0 || !b.mesh) continue;
    b.mesh->bind_instances(instance_buf_);
    glBindVertexArray(b.mesh->vao());
    glUniform1f(u_height, b.mesh->height());
    glEnable(GL_CULL_FACE);
    glUniform3fv(u_albedo, 1, glm::value_ptr(shading_.wood));
    glUniform1i(u_leaves, 0);
    glDrawElementsInstancedBaseInstance(GL_TRIANGLES, b.mesh->wood_count(), GL_UNSIGNED_INT,
                                        nullptr, n, base);
    glDisable(GL_CULL_FACE);
    glUniform3fv(u_albedo, 1, glm::value_ptr(shading_.leaves));
    glUniform1i(u_leaves, 1);
    glDrawElementsInstancedBaseInstance(
        GL_TRIANGLES, b.mesh->leaf_count(), GL_UNSIGNED_INT,
        reinterpret_cast<const void*>(b.mesh->leaf_offset_bytes()), n, base);
    triangles_ += b.mesh->triangles() * size_t(n);
    base += GLuint(n);
  }
  glBindVertexArray(0);
}

bool ForestRenderer::render_ground_shadow(GpuTerrain& terrain, glm::vec2 size,
                                          std::span<const TreeBatch> batches, int texels,
                                          std::string& error) {
  if (!(size.x > 0.0f && size.y > 0.0f) || texels < 16 || texels > 8192) {
    error = "ground shadow: bad size or resolution";
    return false;
  }
  if (terrain.shadow_) glDeleteTextures(1, &terrain.shadow_);
  int levels = 1;
  while ((texels >> levels) > 0) ++levels;
  glCreateTextures(GL_TEXTURE_2D, 1, &terrain.shadow_);
  glTextureStorage2D(terrain.shadow_, levels, GL_RGBA8, texels, texels);
  glTextureParameteri(terrain.shadow_, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
  glTextureParameteri(terrain.shadow_, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(terrain.shadow_, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(terrain.shadow_, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  terrain.shadow_size_ = size;
  GLuint fbo = 0;
  glCreateFramebuffers(1, &fbo);
  glNamedFramebufferTexture(fbo, GL_COLOR_ATTACHMENT0, terrain.shadow_, 0);
  const bool complete = glCheckNamedFramebufferStatus(fbo, GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
  if (complete) {
    // World (x, z) -> texture (u, v) = (x / size.x + 0.5, z / size.y + 0.5); height -> depth 0
    // (coverage only, no depth test).
    glm::mat4 top(0.0f);
    top[0][0] = 2.0f / size.x;  // clip x from world x
    top[2][1] = 2.0f / size.y;  // clip y from world z
    top[3][3] = 1.0f;
    glBindFramebuffer(GL_FRAMEBUFFER, fbo);
    glViewport(0, 0, texels, texels);
    glClearColor(0, 0, 0, 0);
    glClear(GL_COLOR_BUFFER_BIT);
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_BLEND);
    view_proj_ = top;
    draw_trees(batches);
    glEnable(GL_DEPTH_TEST);
    glGenerateTextureMipmap(terrain.shadow_);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDeleteFramebuffers(1, &fbo);
  if (!complete || glGetError() != GL_NO_ERROR) {
    glDeleteTextures(1, &terrain.shadow_);
    terrain.shadow_ = 0;
    error = "ground shadow: GL error while rendering the shadow texture";
    return false;
  }
  return true;
}

}  // namespace canopy::gl
