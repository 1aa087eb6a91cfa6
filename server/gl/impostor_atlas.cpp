#include "impostor_atlas.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>

namespace canopy::gl {
namespace {

constexpr int kMaxClasses = 8;
// vec4s per drawn quad: centre, right, up, region, cuts, and the shape (three uints) with the
// dither (a float); attributes 0-6.
constexpr GLuint kQuadVec4s = 6;
constexpr GLuint kQuadAttribs = 7;
static_assert(kShapeRows == 4 && kShapeSteps == 32,
              "the quad vertex shader packs four bands into two uints and the splits in one");

constexpr const char* kQuadVertex = R"(#version 450 core
layout(location = 0) in vec4 i_centre_tint;
layout(location = 1) in vec4 i_right_alpha;
layout(location = 2) in vec4 i_up_layer;
layout(location = 3) in vec4 i_region;  // texel rectangle in the layer: u0, v0, extent; level
layout(location = 4) in vec4 i_cuts;    // the octagon: see octagon_cuts()
layout(location = 5) in uvec3 i_shape;  // QuadShape: two bytes a band, then the three splits
layout(location = 6) in float i_dither; // QuadSampling::dither
out vec2 v_uv;
flat out float v_layer;
flat out float v_tint;
flat out float v_alpha;
flat out float v_level;
flat out vec4 v_uv_bounds;
flat out float v_dither;
uniform mat4 u_view_proj;
uniform float u_layer_texels;
uniform int u_shaped;  // 1: the shape, a strip of 16 vertices; 0: the octagon, 8
const float kSteps = 32.0;  // kShapeSteps
// The octagon's vertices counter-clockwise from the bottom edge (v0..v7), visited as a strip
// 0 1 7 2 6 3 5 4; with no cuts the pairs on each corner coincide and it is the square.
vec2 octagon_vertex(int k, vec4 s) {
  if (k == 0) return vec2(1.0 - s.w, -1.0);
  if (k == 1) return vec2(s.y - 1.0, -1.0);
  if (k == 2) return vec2(1.0, 1.0 - s.y);
  if (k == 3) return vec2(1.0, s.x - 1.0);
  if (k == 4) return vec2(s.x - 1.0, 1.0);
  if (k == 5) return vec2(1.0 - s.z, 1.0);
  if (k == 6) return vec2(-1.0, s.z - 1.0);
  return vec2(-1.0, 1.0 - s.w);
}
const int kStrip[8] = int[](0, 1, 7, 2, 6, 3, 5, 4);
// Band k's four corners (bottom left, bottom right, top left, top right) are vertices 4k to
// 4k+3 of one strip; the two triangles joining a band to the next lie on one horizontal line
// and have no area. An empty band (l > r) collapses onto the quad's axis. Edge e of the bands
// (0 and 4 the square's bottom and top) is at height QuadShape::edge(e) / kShapeSteps.
vec2 shape_vertex(int k) {
  int band = k >> 2, corner = k & 3;
  uint word = band < 2 ? i_shape.x : i_shape.y;
  uint pair = (word >> (16u * uint(band & 1))) & 0xffffu;
  float l = float(pair & 255u) / 127.5 - 1.0, r = float(pair >> 8u) / 127.5 - 1.0;
  int e = band + (corner >> 1);
  float step = e == 0 ? 0.0 : e == 4 ? kSteps : float((i_shape.z >> (8u * uint(e - 1))) & 255u);
  float y = 2.0 * step / kSteps - 1.0;
  return l > r ? vec2(0.0, y) : vec2((corner & 1) == 0 ? l : r, y);
}
void main() {
  vec2 c = u_shaped == 1 ? shape_vertex(gl_VertexID) : octagon_vertex(kStrip[gl_VertexID], i_cuts);
  vec3 p = i_centre_tint.xyz + c.x * i_right_alpha.xyz + c.y * i_up_layer.xyz;
  v_uv = i_region.xy + (c * 0.5 + 0.5) * i_region.z;
  v_layer = i_up_layer.w;
  v_tint = i_centre_tint.w;
  v_alpha = i_right_alpha.w;
  gl_Position = u_view_proj * vec4(p, 1.0);
  // The level, the clamp and the dither: quad_sampling(), on the CPU. Samples stay half a texel
  // inside the slot's rectangle at the level read (its own mip chain ends at 4x4), so
  // neighbours in the atlas never bleed in.
  v_level = i_region.w;
  float half_texel = 0.5 * exp2(v_level) / u_layer_texels;
  v_uv_bounds = vec4(i_region.xy + half_texel, i_region.xy + i_region.z - half_texel);
  v_dither = i_dither;
})";

constexpr const char* kQuadFragment = R"(#version 450 core
in vec2 v_uv;
flat in float v_layer;
flat in float v_tint;
flat in float v_alpha;
flat in float v_level;
flat in vec4 v_uv_bounds;
flat in float v_dither;
uniform sampler2DArray u_tex;
out vec4 o_colour;
)";

constexpr const char* kQuadFragmentMain = R"(
void main() {
  vec2 uv = clamp(v_uv, v_uv_bounds.xy, v_uv_bounds.zw);
  vec4 c = textureLod(u_tex, vec3(uv, v_layer), v_level);  // premultiplied colour
  // Screen-door transparency: keep the fragment with probability alpha (texel coverage times
  // the cross-fade weight). Averaged over pixels this preserves coverage like blending does,
  // but needs no sorting and writes depth. The cut is at one half where v_dither is 0 (see
  // quad_sampling). A negative alpha is the outgoing side of a cross-fade (fade_noise).
  float threshold = mix(0.5, fade_noise(v_alpha), v_dither);
  if (c.a * abs(v_alpha) <= threshold) discard;
  o_colour = vec4(c.rgb / max(c.a, 1e-4) * v_tint, 1.0);
})";

constexpr const char* kMipVertex = R"(#version 450 core
void main() {
  vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
  gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
})";

// Box filter of premultiplied colour: the mean alpha equals the covered fraction. The viewport
// is the slot's rectangle at the level written, so texel (2p, 2p+1) below lies in the slot too.
// The texture's base and max level are both the level read (build_mips), and texelFetch's lod
// counts from the base level, so the level read is lod 0: lod `level - 1` read past the max
// level for every level from 2 on and got zeros, so impostors minified that far drew nothing.
constexpr const char* kMipFragment = R"(#version 450 core
uniform sampler2DArray u_src;
uniform int u_layer;
out vec4 o_colour;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy) * 2;
  vec4 s = texelFetch(u_src, ivec3(p, u_layer), 0)
         + texelFetch(u_src, ivec3(p + ivec2(1, 0), u_layer), 0)
         + texelFetch(u_src, ivec3(p + ivec2(0, 1), u_layer), 0)
         + texelFetch(u_src, ivec3(p + ivec2(1, 1), u_layer), 0);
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

uint64_t block_key(int level, int layer, int x, int y) {
  return uint64_t(level) << 56 | uint64_t(uint32_t(layer)) << 28 | uint64_t(x) << 14 | uint64_t(y);
}

glm::vec3 rotate_y(const glm::vec3& v, float c, float s) {
  return {c * v.x + s * v.z, v.y, -s * v.x + c * v.z};
}
glm::vec3 unrotate_y(const glm::vec3& v, float c, float s) {
  return {c * v.x - s * v.z, v.y, s * v.x + c * v.z};
}

}  // namespace

glm::vec4 octagon_cuts(std::span<const glm::vec2> points, float margin) {
  glm::vec4 s(-1e30f);
  for (const glm::vec2& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    s = glm::max(s, glm::vec4(p.x + p.y, p.x - p.y, -p.x + p.y, -p.x - p.y));
  }
  if (!(s.x > -1e29f)) return glm::vec4(2.0f);
  const float m = std::isfinite(margin) ? std::max(margin, 0.0f) : 2.0f;
  for (int i = 0; i < 4; ++i) s[i] = std::clamp(s[i] + m, 0.0f, 2.0f);
  // Neighbouring cuts meet on an edge only if they sum to 2 or more: otherwise both move out
  // (which only loosens the other pairs), so the vertices stay on the square's edges.
  const auto meet = [](float& u, float& v) {
    const float lack = 2.0f - (u + v);
    if (lack <= 0.0f) return;
    u = std::min(2.0f, u + 0.5f * lack);
    v = std::max(v, 2.0f - u);
  };
  meet(s.y, s.w);  // bottom edge: a - b and -a - b
  meet(s.x, s.y);  // right edge
  meet(s.x, s.z);  // top edge
  meet(s.z, s.w);  // left edge
  return s;
}

QuadShape shape_spans(std::span<const uint8_t> rgba, int size, int margin) {
  QuadShape out;
  for (int k = 0; k < kShapeRows; ++k)
    out.spans[size_t(2 * k)] = 255, out.spans[size_t(2 * k + 1)] = 0;
  if (size < 1 || rgba.size() < size_t(size) * size_t(size) * 4) return out;
  margin = std::max(margin, 0);
  std::vector<int> lo(size_t(size), size), hi(size_t(size), -1);  // per texel row
  for (int y = 0; y < size; ++y) {
    const uint8_t* row = rgba.data() + size_t(y) * size_t(size) * 4;
    for (int x = 0; x < size; ++x) {
      if (row[size_t(x) * 4 + 3] == 0) continue;
      lo[size_t(y)] = std::min(lo[size_t(y)], x);
      hi[size_t(y)] = x;
    }
  }
  // A band from height step i to step j: the texel rows it overlaps, widened by the margin, and
  // the covered columns there (widened too); its area in texels by steps.
  constexpr int S = kShapeSteps;
  struct Span {
    int l = 0, r = -1;  // texel columns [l, r)
  };
  std::array<std::array<Span, S + 1>, S + 1> span{};
  std::array<std::array<long, S + 1>, S + 1> area{};
  for (int i = 0; i < S; ++i) {
    int y = std::max(0, i * size / S - margin), l = size, r = -1;
    for (int j = i + 1; j <= S; ++j) {
      // Rows from the band's bottom (fixed for i) up to its top, which rises with j.
      for (const int y1 = std::min(size, (j * size + S - 1) / S + margin); y < y1; ++y)
        l = std::min(l, lo[size_t(y)]), r = std::max(r, hi[size_t(y)]);
      if (r < l) continue;
      Span& sp = span[size_t(i)][size_t(j)];
      sp = {std::max(0, l - margin), std::min(size, r + 1 + margin)};
      area[size_t(i)][size_t(j)] = long(sp.r - sp.l) * (j - i);
    }
  }
  const auto total = [&](int a, int b, int c) {
    return area[0][size_t(a)] + area[size_t(a)][size_t(b)] + area[size_t(b)][size_t(c)] +
           area[size_t(c)][S];
  };
  long best = total(out.splits[0], out.splits[1], out.splits[2]);  // equal quarters unless beaten
  for (int a = 1; a < S; ++a)
    for (int b = a + 1; b < S; ++b)
      for (int c = b + 1; c < S; ++c)
        if (const long t = total(a, b, c); t < best)
          best = t, out.splits = {uint8_t(a), uint8_t(b), uint8_t(c)};
  for (int k = 0; k < kShapeRows; ++k) {
    const Span sp = span[size_t(out.edge(k))][size_t(out.edge(k + 1))];
    if (sp.r <= sp.l) continue;
    // Texel x spans [x, x + 1) of the square's `size`; 255 steps across it, rounded outwards.
    const double left = double(sp.l) / double(size), right = double(sp.r) / double(size);
    out.spans[size_t(2 * k)] = uint8_t(std::clamp(std::floor(left * 255.0), 0.0, 255.0));
    out.spans[size_t(2 * k + 1)] = uint8_t(std::clamp(std::ceil(right * 255.0), 0.0, 255.0));
  }
  return out;
}

float shape_share(const QuadShape& shape) {
  float share = 0;
  for (int k = 0; k < kShapeRows; ++k) {
    if (shape.empty(k)) continue;
    const int width = shape.spans[size_t(2 * k + 1)] - shape.spans[size_t(2 * k)];
    share += float(width) / 255.0f * float(shape.edge(k + 1) - shape.edge(k)) / float(kShapeSteps);
  }
  return share;
}

float octagon_share(const glm::vec4& cuts) {
  // Each cut corner is a right triangle with legs 2 - cut; neighbours sum to 2 or more, so the
  // four never overlap.
  float area = 4.0f;
  for (int i = 0; i < 4; ++i) {
    const float leg = 2.0f - std::clamp(cuts[i], 0.0f, 2.0f);
    area -= 0.5f * leg * leg;
  }
  return area / 4.0f;
}

QuadSampling quad_sampling(const QuadDraw& q, int slot_size, int max_level,
                           const glm::mat4& view_proj, glm::vec2 viewport_px) {
  QuadSampling out;
  const glm::vec4 m = view_proj * glm::vec4(q.centre, 1.0f);
  const glm::vec4 rx = view_proj * glm::vec4(q.centre + q.right, 1.0f);
  const glm::vec4 uy = view_proj * glm::vec4(q.centre + q.up, 1.0f);
  if (m.w > 1e-4f && rx.w > 1e-4f && uy.w > 1e-4f) {
    const glm::vec2 half = 0.5f * viewport_px;
    const glm::vec2 mp = glm::vec2(m) / m.w * half;
    const float px = std::min(glm::length(glm::vec2(rx) / rx.w * half - mp),
                              glm::length(glm::vec2(uy) / uy.w * half - mp));
    if (px > 0.0f && std::isfinite(px)) out.px = px;
  }
  const float texels = 0.5f * float(slot_size);  // centre to edge
  if (out.px > 0.0f) out.lod = std::clamp(std::log2(texels / out.px), -64.0f, 64.0f);
  out.level = int(std::floor(std::clamp(out.lod + 0.5f, 0.0f, float(std::max(0, max_level)))));
  // Magnified or 1:1 (level 0), texels are covered or not and bilinear edges are best cut at
  // one half, like the rasterised geometry they replace; minified texels average partial
  // coverage, which the dither reproduces on average. Cross-fades are dithered throughout.
  out.dither = std::abs(q.alpha) < 0.999f ? 1.0f : std::clamp(out.lod, 0.0f, 1.0f);
  return out;
}

QuadDraw place_quad(const BakedQuad& q, const InstanceGPU& inst, float model_height, Slot slot) {
  QuadDraw d;
  d.slot = slot;
  d.centre = glm::vec3(inst.x, inst.y + 0.5f * model_height * inst.scale, inst.z) +
             rotate_y(q.offset, inst.cos_yaw, inst.sin_yaw) * inst.scale;
  d.right = rotate_y(q.right, inst.cos_yaw, inst.sin_yaw) * inst.scale;
  d.up = rotate_y(q.up, inst.cos_yaw, inst.sin_yaw) * inst.scale;
  d.tint = inst.tint;
  d.alpha = inst.alpha;
  d.cuts = q.cuts;
  return d;
}

ImpostorAtlas::~ImpostorAtlas() { release(); }

void ImpostorAtlas::release() {
  if (texture_) glDeleteTextures(1, &texture_);
  if (depth_) glDeleteRenderbuffers(1, &depth_);
  if (fbo_) glDeleteFramebuffers(1, &fbo_);
  if (quad_prog_) glDeleteProgram(quad_prog_);
  if (mip_prog_) glDeleteProgram(mip_prog_);
  if (quad_vao_) glDeleteVertexArrays(1, &quad_vao_);
  if (quad_buf_) glDeleteBuffers(1, &quad_buf_);
  texture_ = depth_ = fbo_ = quad_prog_ = mip_prog_ = quad_vao_ = quad_buf_ = 0;
  quad_cap_ = 0;
  shapes_.clear();
  pending_.clear();
  last_shaped_ = 0;
  free_.clear();
  free_set_.clear();
  used_.clear();
  layers_ = 0;
  peak_bytes_ = 0;
  grows_ = 0;
}

size_t ImpostorAtlas::slot_bytes(int size) {
  size_t total = 0;
  for (int l = 0; l < mip_levels(size); ++l) total += size_t(size >> l) * size_t(size >> l) * 4;
  return total;
}

size_t ImpostorAtlas::layers_bytes(int size, int layers) {
  if (layers <= 0) return 0;
  const size_t depth = size_t(size) * size_t(size) * 4;  // the DEPTH24 bake target
  return slot_bytes(size) * size_t(layers) + depth;
}

bool ImpostorAtlas::init(const AtlasConfig& config, std::string& error) {
  release();
  cfg_ = config;
  const std::vector<int>& sizes = cfg_.sizes;
  if (sizes.empty() || sizes.size() > kMaxClasses) {
    error = "impostor atlas: between 1 and 8 size classes";
    return false;
  }
  for (size_t i = 0; i < sizes.size(); ++i) {
    if (sizes[i] < 8 || (sizes[i] & (sizes[i] - 1)) != 0 || sizes[i] > 8192 ||
        (i > 0 && sizes[i] != 2 * sizes[i - 1])) {
      error = "impostor atlas: sizes must be consecutive powers of two from 8 to 8192";
      return false;
    }
  }
  cfg_.max_layers = std::max({cfg_.max_layers, cfg_.initial_layers, 1});
  if (cfg_.initial_layers == AtlasConfig::kFillCap) {
    if (!cfg_.max_bytes) {
      error = "impostor atlas: filling the cap at init needs a cap (max_bytes)";
      return false;
    }
    cfg_.initial_layers = fit_layers(cfg_.max_layers);
  }
  if (cfg_.max_bytes && bytes_for(cfg_.initial_layers) > cfg_.max_bytes) {
    error = "impostor atlas: " + std::to_string(cfg_.initial_layers) + " initial layers need " +
            std::to_string(bytes_for(cfg_.initial_layers) >> 10) + " KiB, over the cap of " +
            std::to_string(cfg_.max_bytes >> 10) + " KiB";
    return false;
  }
  free_.assign(sizes.size(), {});
  used_.assign(sizes.size(), 0);
  if (cfg_.initial_layers > 0) {
    while (glGetError() != GL_NO_ERROR) {
    }
    resize(cfg_.initial_layers);
    if (glGetError() == GL_OUT_OF_MEMORY) {
      error = "impostor atlas: out of GPU memory for " + std::to_string(cfg_.initial_layers) +
              " layers (" + std::to_string(bytes() >> 20) + " MiB; lower impostors.cache_mb)";
      release();
      return false;
    }
  }
  glCreateFramebuffers(1, &fbo_);
  const std::string quad_fragment = std::string(kQuadFragment) + kScreenDoorGlsl + kQuadFragmentMain;
  quad_prog_ = build_program(kQuadVertex, quad_fragment.c_str(), error);
  if (!quad_prog_) return false;
  mip_prog_ = build_program(kMipVertex, kMipFragment, error);
  if (!mip_prog_) return false;
  glCreateVertexArrays(1, &quad_vao_);
  for (GLuint a = 0; a < kQuadAttribs; ++a) {
    glEnableVertexArrayAttrib(quad_vao_, a);
    if (a == 5)
      glVertexArrayAttribIFormat(quad_vao_, a, 3, GL_UNSIGNED_INT, a * 16);
    else if (a == 6)
      glVertexArrayAttribFormat(quad_vao_, a, 1, GL_FLOAT, GL_FALSE, 5 * 16 + 12);
    else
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

// --- the buddy allocator: a free block of class k is a square of sizes[k] texels, aligned to
// its size; four free siblings merge into their parent. free_set_ is the truth, the per-class
// vectors are stacks that may hold stale keys (skipped when popped).

void ImpostorAtlas::push_free(int k, int layer, int x, int y) {
  free_set_.insert(block_key(k, layer, x, y));
  free_[size_t(k)].push_back({layer, x, y});
}

bool ImpostorAtlas::pop_free(int k, Block& out) {
  auto& stack = free_[size_t(k)];
  while (!stack.empty()) {
    const Block b = stack.back();
    stack.pop_back();
    if (free_set_.erase(block_key(k, b.layer, b.x, b.y))) {
      out = b;
      return true;
    }
  }
  return false;
}

bool ImpostorAtlas::has_free(int k) const {
  for (const Block& b : free_[size_t(k)])
    if (free_set_.count(block_key(k, b.layer, b.x, b.y))) return true;
  return false;
}

bool ImpostorAtlas::has_room(int size_class) const {
  if (size_class < 0 || size_class >= class_count()) return false;
  for (int k = size_class; k < class_count(); ++k)
    if (has_free(k)) return true;
  return layers_ < cfg_.max_layers && (!cfg_.max_bytes || bytes_for(layers_ + 1) <= cfg_.max_bytes);
}

Slot ImpostorAtlas::allocate(int size_class) {
  if (size_class < 0 || size_class >= class_count()) return {};
  const int top = class_count() - 1;
  Block b;
  int k = size_class;
  while (k <= top && !pop_free(k, b)) ++k;
  if (k > top) {
    if (!grow() || !pop_free(top, b)) return {};
    k = top;
  }
  while (k > size_class) {  // split: keep the first quarter, free the other three
    --k;
    const int s = size_of(k);
    push_free(k, b.layer, b.x + s, b.y + s);
    push_free(k, b.layer, b.x, b.y + s);
    push_free(k, b.layer, b.x + s, b.y);
  }
  ++used_[size_t(size_class)];
  return {size_class, b.layer, b.x, b.y};
}

void ImpostorAtlas::free(Slot slot) {
  if (!slot.valid() || slot.size_class >= class_count() || slot.layer >= layers_) return;
  shapes_.erase(block_key(slot.size_class, slot.layer, slot.x, slot.y));
  std::erase_if(pending_, [&](const Pending& p) { return p.slot == slot; });
  --used_[size_t(slot.size_class)];
  int k = slot.size_class, x = slot.x, y = slot.y;
  const int top = class_count() - 1;
  while (k < top) {
    const int s = size_of(k), parent = size_of(k + 1);
    const int px = x & ~(parent - 1), py = y & ~(parent - 1);
    bool siblings_free = true;
    for (int i = 0; i < 4 && siblings_free; ++i) {
      const int sx = px + (i & 1) * s, sy = py + (i >> 1) * s;
      if (sx == x && sy == y) continue;
      siblings_free = free_set_.count(block_key(k, slot.layer, sx, sy)) != 0;
    }
    if (!siblings_free) break;
    for (int i = 0; i < 4; ++i)  // their stack entries go stale
      free_set_.erase(block_key(k, slot.layer, px + (i & 1) * s, py + (i >> 1) * s));
    x = px, y = py, ++k;
  }
  push_free(k, slot.layer, x, y);
}

int ImpostorAtlas::used(int size_class) const {
  return size_class >= 0 && size_class < class_count() ? used_[size_t(size_class)] : 0;
}

int ImpostorAtlas::fit_layers(int wanted) const {
  int layers = std::min(cfg_.max_layers, wanted);
  while (layers > 0 && cfg_.max_bytes && bytes_for(layers) > cfg_.max_bytes) --layers;
  return layers;
}

// Doubles the array (at least 2 layers, at most max_layers and what fits under the byte cap).
bool ImpostorAtlas::grow() {
  const int layers = fit_layers(std::max(2, layers_ * 2));
  if (layers <= layers_) return false;
  resize(layers);
  ++grows_;
  return true;
}

void ImpostorAtlas::resize(int layers) {
  const int s = layer_size();
  const GLuint next = make_array(s, layers);
  if (texture_) {
    for (int level = 0; level < mip_levels(s); ++level)
      glCopyImageSubData(texture_, GL_TEXTURE_2D_ARRAY, level, 0, 0, 0, next, GL_TEXTURE_2D_ARRAY,
                         level, 0, 0, 0, s >> level, s >> level, layers_);
    glDeleteTextures(1, &texture_);
  }
  texture_ = next;
  if (!depth_) {
    glCreateRenderbuffers(1, &depth_);
    glNamedRenderbufferStorage(depth_, GL_DEPTH_COMPONENT24, s, s);
  }
  for (int l = layers - 1; l >= layers_; --l) push_free(class_count() - 1, l, 0, 0);
  layers_ = layers;
  peak_bytes_ = std::max(peak_bytes_, bytes());
}

BakedQuad ImpostorAtlas::bake(ForestRenderer& renderer, const GpuMesh& mesh, const BakeInput& in,
                              Slot slot) {
  InstanceGPU opaque = in.instance;
  opaque.tint = 1.0f;  // tint is applied when the quad is drawn, per instance
  opaque.alpha = 1.0f;
  const TreeBatch batch{&mesh, std::span<const InstanceGPU>(&opaque, 1)};
  return bake(renderer, std::span<const TreeBatch>(&batch, 1), in, slot);
}

BakedQuad ImpostorAtlas::bake(ForestRenderer& renderer, std::span<const TreeBatch> batches,
                              const BakeInput& in, Slot slot) {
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
  bake_points_.clear();
  auto extend = [&](const glm::vec3& p) {
    const glm::vec4 v = view * glm::vec4(p, 1.0f);
    const float depth = std::max(-v.z, 1e-3f);
    bake_points_.emplace_back(v.x / depth, v.y / depth);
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
  const int size = size_of(slot.size_class);
  // One empty texel on every side (against bleeding) plus 2 % for hull points between the
  // support directions.
  const float pad = 1.02f * float(size) / float(size - 2);
  const float cx = 0.5f * (x0 + x1), cy = 0.5f * (y0 + y1);
  const float hx = std::clamp(0.5f * (x1 - x0) * pad, 1e-4f, 50.0f);
  const float hy = std::clamp(0.5f * (y1 - y0) * pad, 1e-4f, 50.0f);
  const float n = std::max(z_near * 0.9f, 1e-3f), f = std::max(z_far * 1.1f, n * 2.0f);
  const glm::mat4 proj = glm::frustum((cx - hx) * n, (cx + hx) * n, (cy - hy) * n, (cy + hy) * n, n, f);

  glNamedFramebufferTextureLayer(fbo_, GL_COLOR_ATTACHMENT0, texture_, 0, slot.layer);
  glNamedFramebufferRenderbuffer(fbo_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
  renderer.begin_target(fbo_, size, size, view, proj, /*transparent=*/true, slot.x, slot.y);
  renderer.draw_trees(batches);
  build_mips(slot);
  // The old shape is the old tree's; the new one is read once the bake has run (refine()).
  shapes_.erase(block_key(slot.size_class, slot.layer, slot.x, slot.y));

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
  // The octagon in the quad's own coordinates, with the same 2 % as the frustum for hull
  // points between the support directions and two texels for the mip levels' wider texels.
  for (glm::vec2& p : bake_points_) p = {(p.x - cx) / hx, (p.y - cy) / hy};
  q.cuts = octagon_cuts(bake_points_, 0.04f + 4.0f / float(size));
  const auto it = std::find_if(pending_.begin(), pending_.end(),
                               [&](const Pending& p) { return p.slot == slot; });
  if (it != pending_.end())
    it->octagon_share = octagon_share(q.cuts);
  else
    pending_.push_back({slot, octagon_share(q.cuts)});
  return q;
}

void ImpostorAtlas::build_mips(Slot slot) {
  const int size = size_of(slot.size_class);
  const int levels = mip_levels(size);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_BLEND);
  glUseProgram(mip_prog_);
  glBindTextureUnit(0, texture_);
  glUniform1i(glGetUniformLocation(mip_prog_, "u_src"), 0);
  glUniform1i(glGetUniformLocation(mip_prog_, "u_layer"), slot.layer);
  glNamedFramebufferRenderbuffer(fbo_, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
  glBindVertexArray(quad_vao_);
  for (int level = 1; level < levels; ++level) {
    // Sample only level-1 (the base level: texelFetch lod 0) while writing `level`: no
    // feedback loop.
    glTextureParameteri(texture_, GL_TEXTURE_BASE_LEVEL, level - 1);
    glTextureParameteri(texture_, GL_TEXTURE_MAX_LEVEL, level - 1);
    glNamedFramebufferTextureLayer(fbo_, GL_COLOR_ATTACHMENT0, texture_, level, slot.layer);
    glViewport(slot.x >> level, slot.y >> level, size >> level, size >> level);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }
  glTextureParameteri(texture_, GL_TEXTURE_BASE_LEVEL, 0);
  glTextureParameteri(texture_, GL_TEXTURE_MAX_LEVEL, mip_levels(layer_size()) - 1);
  glEnable(GL_DEPTH_TEST);
}

void ImpostorAtlas::draw(std::span<QuadDraw> quads, const glm::mat4& view_proj,
                         const glm::vec3& eye) {
  last_shaped_ = 0;
  if (quads.empty() || !texture_) return;
  // One array for every size, front to back so the depth test rejects hidden quads' fragments
  // early: the shaped quads in one draw, then the octagons in another.
  std::sort(quads.begin(), quads.end(), [&](const QuadDraw& a, const QuadDraw& b) {
    const glm::vec3 da = a.centre - eye, db = b.centre - eye;
    return glm::dot(da, da) < glm::dot(db, db);
  });
  GLint vp[4] = {0, 0, 1, 1};
  glGetIntegerv(GL_VIEWPORT, vp);
  const glm::vec2 viewport{float(vp[2]), float(vp[3])};
  sampling_.resize(quads.size());
  shaped_.assign(quads.size(), nullptr);
  for (size_t i = 0; i < quads.size(); ++i) {
    const QuadDraw& q = quads[i];
    const int size = size_of(q.slot.size_class);
    sampling_[i] = quad_sampling(q, size, mip_levels(size) - 1, view_proj, viewport);
    // A shape where the quad is drawn kShapeMinPx tall or more at mip level 0 or 1.
    if (!shapes_on_ || !(2.0f * sampling_[i].px >= kShapeMinPx) || sampling_[i].level > 1) continue;
    const auto it = shapes_.find(block_key(q.slot.size_class, q.slot.layer, q.slot.x, q.slot.y));
    if (it != shapes_.end() && it->second.drawn()) shaped_[i] = &it->second;
    last_shaped_ += shaped_[i] != nullptr;
  }
  const float inv = 1.0f / float(layer_size());
  std::vector<glm::vec4>& data = quad_data_;
  data.clear();
  data.reserve(quads.size() * kQuadVec4s);
  for (const bool with_shape : {true, false}) {
    for (size_t i = 0; i < quads.size(); ++i) {
      if ((shaped_[i] != nullptr) != with_shape) continue;
      const QuadDraw& q = quads[i];
      const int size = size_of(q.slot.size_class);
      data.emplace_back(q.centre, q.tint);
      data.emplace_back(q.right, q.alpha);
      data.emplace_back(q.up, float(q.slot.layer));
      data.emplace_back(float(q.slot.x) * inv, float(q.slot.y) * inv, float(size) * inv,
                        float(sampling_[i].level));
      data.push_back(q.cuts);
      glm::vec4 last(0.0f);  // the bytes of the shape, read as three uints, then the dither
      if (shaped_[i]) {
        const QuadShape& b = shaped_[i]->bands;
        std::array<uint32_t, 3> words{};
        std::memcpy(words.data(), b.spans.data(), sizeof(b.spans));
        words[2] = uint32_t(b.splits[0]) | uint32_t(b.splits[1]) << 8 | uint32_t(b.splits[2]) << 16;
        std::memcpy(&last, words.data(), sizeof(words));
      }
      last.w = sampling_[i].dither;
      data.push_back(last);
    }
  }
  const size_t bytes = data.size() * sizeof(glm::vec4);
  if (bytes > quad_cap_) {
    if (quad_buf_) glDeleteBuffers(1, &quad_buf_);
    quad_cap_ = bytes * 2;
    glCreateBuffers(1, &quad_buf_);
    glNamedBufferStorage(quad_buf_, GLsizeiptr(quad_cap_), nullptr, GL_DYNAMIC_STORAGE_BIT);
  }
  glNamedBufferSubData(quad_buf_, 0, GLsizeiptr(bytes), data.data());
  glVertexArrayVertexBuffer(quad_vao_, 0, quad_buf_, 0, kQuadVec4s * sizeof(glm::vec4));

  glUseProgram(quad_prog_);
  glUniformMatrix4fv(glGetUniformLocation(quad_prog_, "u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(view_proj));
  glUniform1i(glGetUniformLocation(quad_prog_, "u_tex"), 0);
  glUniform1f(glGetUniformLocation(quad_prog_, "u_layer_texels"), float(layer_size()));
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  glBindVertexArray(quad_vao_);
  glBindTextureUnit(0, texture_);
  const GLint shaped_loc = glGetUniformLocation(quad_prog_, "u_shaped");
  const GLsizei n_shaped = GLsizei(last_shaped_), n = GLsizei(quads.size());
  if (n_shaped > 0) {
    glUniform1i(shaped_loc, 1);
    glDrawArraysInstancedBaseInstance(GL_TRIANGLE_STRIP, 0, 4 * kShapeRows, n_shaped, 0);
  }
  if (n > n_shaped) {
    glUniform1i(shaped_loc, 0);
    glDrawArraysInstancedBaseInstance(GL_TRIANGLE_STRIP, 0, 8, n - n_shaped, GLuint(n_shaped));
  }
  glBindVertexArray(0);
}

int ImpostorAtlas::refine(int max_slots) {
  int done = 0;
  size_t i = 0;
  for (; i < pending_.size() && done < max_slots; ++i) {
    const Slot slot = pending_[i].slot;
    if (!slot.valid() || slot.size_class >= class_count() || slot.layer >= layers_) continue;
    read_slot(slot, refine_rgba_, 0);
    SlotShape& shape = shapes_[block_key(slot.size_class, slot.layer, slot.x, slot.y)];
    shape.bands = shape_spans(refine_rgba_, size_of(slot.size_class), kShapeMarginTexels);
    shape.share = shape_share(shape.bands);
    shape.octagon_share = pending_[i].octagon_share;
    ++done;
  }
  pending_.erase(pending_.begin(), pending_.begin() + std::ptrdiff_t(i));
  return done;
}

bool ImpostorAtlas::shape_of(Slot slot, SlotShape& out) const {
  const auto it = shapes_.find(block_key(slot.size_class, slot.layer, slot.x, slot.y));
  if (it == shapes_.end()) return false;
  out = it->second;
  return true;
}

void ImpostorAtlas::read_slot(Slot slot, std::vector<uint8_t>& rgba, int level) const {
  const int size = size_of(slot.size_class);
  level = std::clamp(level, 0, mip_levels(size) - 1);
  const int n = size >> level;
  rgba.resize(size_t(n) * size_t(n) * 4);
  glGetTextureSubImage(texture_, level, slot.x >> level, slot.y >> level, slot.layer, n, n, 1,
                       GL_RGBA, GL_UNSIGNED_BYTE, GLsizei(rgba.size()), rgba.data());
}

int ImpostorAtlas::levels_of(int size_class) const {
  return mip_levels(size_of(size_class));
}

}  // namespace canopy::gl
