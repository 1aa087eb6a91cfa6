#include "impostor_atlas.hpp"

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <cmath>

namespace canopy::gl {
namespace {

constexpr int kMaxClasses = 8;

constexpr const char* kQuadVertex = R"(#version 450 core
layout(location = 0) in vec4 i_centre_tint;
layout(location = 1) in vec4 i_right_alpha;
layout(location = 2) in vec4 i_up_layer;
layout(location = 3) in vec4 i_class;
uniform mat4 u_view_proj;
out vec2 v_uv;
flat out float v_layer;
flat out float v_tint;
flat out float v_alpha;
const vec2 kCorner[4] = vec2[](vec2(-1, -1), vec2(1, -1), vec2(-1, 1), vec2(1, 1));
void main() {
  vec2 c = kCorner[gl_VertexID];
  vec3 p = i_centre_tint.xyz + c.x * i_right_alpha.xyz + c.y * i_up_layer.xyz;
  v_uv = c * 0.5 + 0.5;
  v_layer = i_up_layer.w;
  v_tint = i_centre_tint.w;
  v_alpha = i_right_alpha.w;
  gl_Position = u_view_proj * vec4(p, 1.0);
})";

constexpr const char* kQuadFragment = R"(#version 450 core
in vec2 v_uv;
flat in float v_layer;
flat in float v_tint;
flat in float v_alpha;
uniform sampler2DArray u_tex;
out vec4 o_colour;
)";

constexpr const char* kQuadFragmentMain = R"(
void main() {
  vec4 c = texture(u_tex, vec3(v_uv, v_layer));  // premultiplied colour
  // Screen-door transparency: keep the fragment with probability alpha (texel coverage times
  // the cross-fade weight). Averaged over pixels this preserves coverage like blending does,
  // but needs no sorting and writes depth.
  // Magnified or 1:1 (level 0), texels are covered or not and bilinear edges are best cut at
  // one half, like the rasterised geometry they replace; minified texels average partial
  // coverage, which the dither reproduces on average.
  float ign = screen_door_noise();
  float lod = clamp(textureQueryLod(u_tex, v_uv).y, 0.0, 1.0);
  float threshold = mix(0.5, ign, lod);
  if (v_alpha < 0.999) threshold = ign;  // cross-fades are dithered throughout
  if (c.a * v_alpha <= threshold) discard;
  o_colour = vec4(c.rgb / max(c.a, 1e-4) * v_tint, 1.0);
})";

constexpr const char* kMipVertex = R"(#version 450 core
void main() {
  vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
})";

// Box filter of premultiplied colour: the mean alpha equals the covered fraction.
constexpr const char* kMipFragment = R"(#version 450 core
uniform sampler2DArray u_src;
uniform int u_layer;
uniform int u_level;
out vec4 o_colour;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy) * 2;
  vec4 s = texelFetch(u_src, ivec3(p, u_layer), u_level)
         + texelFetch(u_src, ivec3(p + ivec2(1, 0), u_layer), u_level)
         + texelFetch(u_src, ivec3(p + ivec2(0, 1), u_layer), u_level)
         + texelFetch(u_src, ivec3(p + ivec2(1, 1), u_layer), u_level);
  o_colour = s * 0.25;
})";

int mip_levels(int size) {
  int levels = 1;
  while ((size >> levels) >= 4) ++levels;  // stop at 4x4
  return levels;
}

GLuint make_array(int size, int layers) {
  GLuint tex = 0;
  glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &tex);
  glTextureStorage3D(tex, mip_levels(size), GL_RGBA8, size, size, layers);
  // Bilinear within the nearest mip level: on llvmpipe, trilinear costs about 1.6x and 4x
  // anisotropic about 2x more fill time for impostor quads (measured in canopy-bench, one
  // run alternating settings), and quad fill is the largest part of an impostored frame there.
  glTextureParameteri(tex, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_NEAREST);
  glTextureParameteri(tex, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return tex;
}

glm::vec3 rotate_y(const glm::vec3& v, float c, float s) {
  return {c * v.x + s * v.z, v.y, -s * v.x + c * v.z};
}
glm::vec3 unrotate_y(const glm::vec3& v, float c, float s) {
  return {c * v.x - s * v.z, v.y, s * v.x + c * v.z};
}

}  // namespace

QuadDraw place_quad(const BakedQuad& q, const InstanceGPU& inst, float model_height, Slot slot) {
  QuadDraw d;
  d.slot = slot;
  d.centre = glm::vec3(inst.x, inst.y + 0.5f * model_height * inst.scale, inst.z) +
             rotate_y(q.offset, inst.cos_yaw, inst.sin_yaw) * inst.scale;
  d.right = rotate_y(q.right, inst.cos_yaw, inst.sin_yaw) * inst.scale;
  d.up = rotate_y(q.up, inst.cos_yaw, inst.sin_yaw) * inst.scale;
  d.tint = inst.tint;
  d.alpha = inst.alpha;
  return d;
}

ImpostorAtlas::~ImpostorAtlas() { release(); }

void ImpostorAtlas::release() {
  if (!textures_.empty()) glDeleteTextures(GLsizei(textures_.size()), textures_.data());
  if (!depth_.empty()) glDeleteRenderbuffers(GLsizei(depth_.size()), depth_.data());
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (quad_prog_) glDeleteProgram(quad_prog_);
  if (mip_prog_) glDeleteProgram(mip_prog_);
  if (quad_vao_) glDeleteVertexArrays(1, &quad_vao_);
  if (quad_buf_) glDeleteBuffers(1, &quad_buf_);
  textures_.clear();
  depth_.clear();
  free_.clear();
  used_.clear();
  fbo_ = quad_prog_ = mip_prog_ = quad_vao_ = quad_buf_ = 0;
}

size_t ImpostorAtlas::slot_bytes(int size) {
  size_t total = 0;
  for (int l = 0; l < mip_levels(size); ++l) total += size_t(size >> l) * size_t(size >> l) * 4;
  return total;
}

size_t ImpostorAtlas::bytes() const {
  size_t total = 0;
  for (const SizeClass& c : classes_) total += slot_bytes(c.size) * size_t(c.layers);
  return total;
}

bool ImpostorAtlas::init(const std::vector<SizeClass>& classes, std::string& error) {
  release();
  if (classes.empty() || classes.size() > kMaxClasses) {
    error = "impostor atlas: between 1 and 8 size classes";
    return false;
  }
  classes_ = classes;
  for (SizeClass& c : classes_) {
    c.max_layers = std::max(c.max_layers, c.layers);
    if (c.size < 8 || (c.size & (c.size - 1)) != 0 || c.layers < 1) {
      error = "impostor atlas: sizes must be powers of two >= 8 with at least one layer";
      return false;
    }
    textures_.push_back(make_array(c.size, c.layers));
    std::vector<int> free_layers;
    for (int l = c.layers - 1; l >= 0; --l) free_layers.push_back(l);
    free_.push_back(std::move(free_layers));
    used_.push_back(0);
    GLuint rb = 0;
    glCreateRenderbuffers(1, &rb);
    glNamedRenderbufferStorage(rb, GL_DEPTH_COMPONENT24, c.size, c.size);
    depth_.push_back(rb);
  }
  glCreateFramebuffers(1, &fbo_);
  const std::string quad_fragment = std::string(kQuadFragment) + kScreenDoorGlsl + kQuadFragmentMain;
  quad_prog_ = build_program(kQuadVertex, quad_fragment.c_str(), error);
  if (!quad_prog_) return false;
  mip_prog_ = build_program(kMipVertex, kMipFragment, error);
  if (!mip_prog_) return false;
  glCreateVertexArrays(1, &quad_vao_);
  for (GLuint a = 0; a < 4; ++a) {
    glEnableVertexArrayAttrib(quad_vao_, a);
    glVertexArrayAttribFormat(quad_vao_, a, 4, GL_FLOAT, GL_FALSE, a * 16);
    glVertexArrayAttribBinding(quad_vao_, a, 0);
  }
  glVertexArrayBindingDivisor(quad_vao_, 0, 1);
  if (glGetError() != GL_NO_ERROR) {
    error = "impostor atlas: GL error while allocating " + std::to_string(bytes() >> 20) + " MiB";
    return false;
  }
  return true;
}

Slot ImpostorAtlas::allocate(int size_class) {
  if (size_class < 0 || size_class >= int(classes_.size())) return {};
  auto& pool = free_[size_t(size_class)];
  if (pool.empty() && !grow(size_class)) return {};
  const int layer = pool.back();
  pool.pop_back();
  ++used_[size_t(size_class)];
  return {size_class, layer};
}

void ImpostorAtlas::free(Slot slot) {
  if (!slot.valid() || slot.size_class >= int(classes_.size())) return;
  free_[size_t(slot.size_class)].push_back(slot.layer);
  --used_[size_t(slot.size_class)];
}

int ImpostorAtlas::used(int size_class) const {
  return size_class >= 0 && size_class < int(used_.size()) ? used_[size_t(size_class)] : 0;
}

// Doubles a class's array (bounded by max_layers), copying every level of every layer.
bool ImpostorAtlas::grow(int size_class) {
  SizeClass& c = classes_[size_t(size_class)];
  if (c.layers >= c.max_layers) return false;
  const int layers = std::min(c.max_layers, c.layers * 2);
  const GLuint bigger = make_array(c.size, layers);
  for (int level = 0; level < mip_levels(c.size); ++level) {
    const int s = c.size >> level;
    glCopyImageSubData(textures_[size_t(size_class)], GL_TEXTURE_2D_ARRAY, level, 0, 0, 0, bigger,
                       GL_TEXTURE_2D_ARRAY, level, 0, 0, 0, s, s, c.layers);
  }
  glDeleteTextures(1, &textures_[size_t(size_class)]);
  textures_[size_t(size_class)] = bigger;
  for (int l = layers - 1; l >= c.layers; --l) free_[size_t(size_class)].push_back(l);
  c.layers = layers;
  return true;
}

BakedQuad ImpostorAtlas::bake(ForestRenderer& renderer, const GpuMesh& mesh, const BakeInput& in,
                              Slot slot) {
  const InstanceGPU& inst = in.instance;
  const float r = in.radius * inst.scale, h = in.height * inst.scale;
  const glm::vec3 centre(inst.x, inst.y + 0.5f * h, inst.z);
  glm::vec3 to_centre = centre - in.eye;
  float dist = glm::length(to_centre);
  if (!(dist > 1e-4f)) {  // degenerate: look from the +Z side
    to_centre = glm::vec3(0, 0, -1);
    dist = 1e-4f;
  }
  const glm::vec3 dir = to_centre / dist;
  const glm::vec3 up_hint = std::abs(dir.y) > 0.999f ? glm::vec3(0, 0, -1) : glm::vec3(0, 1, 0);
  const glm::mat4 view = glm::lookAt(in.eye, centre, up_hint);

  // Fit an (asymmetric) frustum to the hull points, or to the cylinder (2 rings of 16 points,
  // radius inflated to cover the chords): the image-plane extent in tangent units.
  float x0 = 1e30f, x1 = -1e30f, y0 = 1e30f, y1 = -1e30f, z_near = 1e30f, z_far = 0;
  auto extend = [&](const glm::vec3& p) {
    const glm::vec4 v = view * glm::vec4(p, 1.0f);
    const float depth = std::max(-v.z, 1e-3f);
    x0 = std::min(x0, v.x / depth);
    x1 = std::max(x1, v.x / depth);
    y0 = std::min(y0, v.y / depth);
    y1 = std::max(y1, v.y / depth);
    z_near = std::min(z_near, depth);
    z_far = std::max(z_far, depth);
  };
  const glm::vec3 base(inst.x, inst.y, inst.z);
  if (!in.hull.empty()) {
    for (const glm::vec3& m : in.hull) extend(base + rotate_y(m, inst.cos_yaw, inst.sin_yaw) * inst.scale);
  } else {
    const float ring = r / std::cos(3.14159265f / 16.0f);
    for (int k = 0; k < 16; ++k) {
      const float a = float(k) * (6.2831853f / 16.0f);
      for (float yy : {-0.5f * h, 0.5f * h})
        extend(centre + glm::vec3(ring * std::cos(a), yy, ring * std::sin(a)));
    }
  }
  const int size = classes_[size_t(slot.size_class)].size;
  // One empty texel on every side (against bleeding) plus 2 % for hull points between the
  // support directions.
  const float pad = 1.02f * float(size) / float(size - 2);
  const float cx = 0.5f * (x0 + x1), cy = 0.5f * (y0 + y1);
  const float hx = std::clamp(0.5f * (x1 - x0) * pad, 1e-4f, 50.0f);
  const float hy = std::clamp(0.5f * (y1 - y0) * pad, 1e-4f, 50.0f);
  const float n = std::max(z_near * 0.9f, 1e-3f), f = std::max(z_far * 1.1f, n * 2.0f);
  const glm::mat4 proj = glm::frustum((cx - hx) * n, (cx + hx) * n, (cy - hy) * n, (cy + hy) * n, n, f);

  glNamedFramebufferTextureLayer(fbo_, GL_COLOR_ATTACHMENT0, textures_[size_t(slot.size_class)], 0,
                                 slot.layer);
  glNamedFramebufferRenderbuffer(fbo_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER,
                                 depth_[size_t(slot.size_class)]);
  renderer.begin_target(fbo_, size, size, view, proj, /*transparent=*/true);
  InstanceGPU opaque = inst;
  opaque.tint = 1.0f;  // tint is applied when the quad is drawn, per instance
  opaque.alpha = 1.0f;
  const TreeBatch batch{&mesh, std::span<const InstanceGPU>(&opaque, 1)};
  renderer.draw_trees(std::span<const TreeBatch>(&batch, 1));
  build_mips(slot);

  // Quad vectors in world space, then into the model frame (unrotate, unscale).
  const glm::vec3 cam_right = glm::normalize(glm::cross(dir, up_hint));
  const glm::vec3 cam_up = glm::cross(cam_right, dir);
  const float s = inst.scale > 0 ? inst.scale : 1.0f;
  BakedQuad q;
  q.offset = unrotate_y((cam_right * cx + cam_up * cy) * dist, inst.cos_yaw, inst.sin_yaw) / s;
  q.right = unrotate_y(cam_right * (hx * dist), inst.cos_yaw, inst.sin_yaw) / s;
  q.up = unrotate_y(cam_up * (hy * dist), inst.cos_yaw, inst.sin_yaw) / s;
  q.view_dir = unrotate_y(dir, inst.cos_yaw, inst.sin_yaw);
  q.distance = dist / s;
  return q;
}

void ImpostorAtlas::build_mips(Slot slot) {
  const GLuint tex = textures_[size_t(slot.size_class)];
  const int size = classes_[size_t(slot.size_class)].size;
  const int levels = mip_levels(size);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glUseProgram(mip_prog_);
  glBindTextureUnit(0, tex);
  glUniform1i(glGetUniformLocation(mip_prog_, "u_src"), 0);
  glUniform1i(glGetUniformLocation(mip_prog_, "u_layer"), slot.layer);
  glNamedFramebufferRenderbuffer(fbo_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glBindVertexArray(quad_vao_);
  for (int level = 1; level < levels; ++level) {
    // Sample only level-1 while writing `level`: no feedback loop.
    glTextureParameteri(tex, GL_TEXTURE_BASE_LEVEL, level - 1);
    glTextureParameteri(tex, GL_TEXTURE_MAX_LEVEL, level - 1);
    glNamedFramebufferTextureLayer(fbo_, GL_COLOR_ATTACHMENT0, tex, level, slot.layer);
    glViewport(0, 0, size >> level, size >> level);
    glUniform1i(glGetUniformLocation(mip_prog_, "u_level"), level - 1);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }
  glTextureParameteri(tex, GL_TEXTURE_BASE_LEVEL, 0);
  glTextureParameteri(tex, GL_TEXTURE_MAX_LEVEL, levels - 1);
  glEnable(GL_DEPTH_TEST);
}

void ImpostorAtlas::draw(std::span<QuadDraw> quads, const glm::mat4& view_proj,
                         const glm::vec3& eye) {
  if (quads.empty()) return;
  // Grouped by size class (one texture array bound per draw), front to back inside a class.
  // Order between quads does not matter otherwise: they are depth-tested and write depth.
  std::sort(quads.begin(), quads.end(), [&](const QuadDraw& a, const QuadDraw& b) {
    if (a.slot.size_class != b.slot.size_class) return a.slot.size_class < b.slot.size_class;
    const glm::vec3 da = a.centre - eye, db = b.centre - eye;
    return glm::dot(da, da) < glm::dot(db, db);
  });
  std::vector<glm::vec4> data;
  data.reserve(quads.size() * 4);
  for (const QuadDraw& q : quads) {
    data.emplace_back(q.centre, q.tint);
    data.emplace_back(q.right, q.alpha);
    data.emplace_back(q.up, float(q.slot.layer));
    data.emplace_back(0, 0, 0, 0);
  }
  const size_t bytes = data.size() * sizeof(glm::vec4);
  if (bytes > quad_cap_) {
    if (quad_buf_) glDeleteBuffers(1, &quad_buf_);
    quad_cap_ = bytes * 2;
    glCreateBuffers(1, &quad_buf_);
    glNamedBufferStorage(quad_buf_, GLsizeiptr(quad_cap_), nullptr, GL_DYNAMIC_STORAGE_BIT);
  }
  glNamedBufferSubData(quad_buf_, 0, GLsizeiptr(bytes), data.data());
  glVertexArrayVertexBuffer(quad_vao_, 0, quad_buf_, 0, 4 * sizeof(glm::vec4));

  glUseProgram(quad_prog_);
  glUniformMatrix4fv(glGetUniformLocation(quad_prog_, "u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(view_proj));
  glUniform1i(glGetUniformLocation(quad_prog_, "u_tex"), 0);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glBindVertexArray(quad_vao_);
  size_t first = 0;
  while (first < quads.size()) {
    const int cls = quads[first].slot.size_class;
    size_t end = first;
    while (end < quads.size() && quads[end].slot.size_class == cls) ++end;
    glBindTextureUnit(0, textures_[size_t(cls)]);
    glDrawArraysInstancedBaseInstance(GL_TRIANGLE_STRIP, 0, 4, GLsizei(end - first), GLuint(first));
    first = end;
  }
  glBindVertexArray(0);
}

void ImpostorAtlas::read_slot(Slot slot, std::vector<uint8_t>& rgba) const {
  const int size = classes_[size_t(slot.size_class)].size;
  rgba.resize(size_t(size) * size * 4);
  glGetTextureSubImage(textures_[size_t(slot.size_class)], 0, 0, 0, slot.layer, size, size, 1,
                       GL_RGBA, GL_UNSIGNED_BYTE, GLsizei(rgba.size()), rgba.data());
}

}  // namespace canopy::gl
