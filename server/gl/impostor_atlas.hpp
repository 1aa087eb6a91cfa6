// canopy::gl::ImpostorAtlas — impostor textures: bake, mipmap, draw.
//
// PURPOSE
//   Texture memory for impostors as ONE GL_TEXTURE_2D_ARRAY whose layers are the largest size
//   class (e.g. 512 px squares), shared by every size class through a buddy allocator: a slot
//   is a square (class, layer, x, y) aligned to its size; a free layer splits into four, four
//   free siblings merge back. Never one texture per impostor (thesis 8.5), and never memory
//   moved between classes. Baking aims a camera from BakeInput::eye (the viewer, or the point
//   ahead of it the planner chose) at the tree's bounding cylinder with a frustum fitted
//   tightly to its projected extent (one empty texel of padding on every side), renders with the
//   true-geometry shader into the slot's rectangle, then builds the slot's own mip chain (down to
//   4x4) by averaging premultiplied colour (mean alpha = covered fraction, so coverage survives
//   minification). Drawing is instanced, front to back, alpha-tested with screen-door
//   dither; samples are clamped inside the slot (no bleeding). Each quad is drawn as an octagon:
//   the square less the corners that the baked tree does not reach (octagon_cuts of its projected
//   hull points), so the rasteriser does not shade the empty corners only to discard them (fill is
//   what impostors cost on a software rasteriser). A quad drawn large (kShapeMinPx tall or more,
//   at mip level 0 or 1) is drawn tighter still, once its slot has a shape: kShapeRows bands of
//   the texture at heights chosen for it, each only as wide as the texels its tree covers there
//   (shape_spans), which leaves out the empty sides of a crown on a bare trunk that the convex
//   octagon keeps (where the octagon is the tighter, it is drawn). The shape is read from the baked
//   texels by refine(), called when nothing is in flight (the frame before was finished), so no
//   frame waits on its own bakes; until then the octagon is drawn. Shapes go in one draw, octagons
//   in another. MEMORY: bytes() is everything held (array with mips, bake depth buffer). The
//   array grows by doubling while it fits under max_bytes and never exceeds it, or is created
//   full at init (initial_layers = kFillCap) and never grows.
// USAGE
//   ImpostorAtlas atlas; atlas.init({{32, 64, 128, 256, 512}, 0, 2048, 64 << 20}, err);
//   if (!atlas.has_room(2)) ...                                   // allocate(2) would fail
//   Slot s = atlas.allocate(2);                                   // invalid Slot when full
//   BakedQuad q = atlas.bake(renderer, mesh, bake_input, s);      // q is in MODEL space
//   atlas.refine();                       // at a frame's start: shapes of earlier bakes
//   atlas.draw(quads, view_proj, eye);                            // after the opaque pass
// DOES NOT
//   Decide which slot holds what or when to re-bake (that is the impostor policy's cache and
//   planner), or evict anything. Slots are handed out by position; the caller tracks their use.
// THREADING
//   Render thread only.
#pragma once

#include <epoxy/gl.h>

#include <array>
#include <cstdint>
#include <glm/glm.hpp>
#include <span>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "gl/mesh.hpp"
#include "gl/renderer.hpp"

namespace canopy::gl {

struct AtlasConfig {
  std::vector<int> sizes;  // slot edge per size class: consecutive powers of two, ascending;
                           // the largest is the layer size
  static constexpr int kFillCap = -1;
  int initial_layers = 0;  // layers created by init (0: on first allocation; kFillCap: all that
                           // fit under max_bytes and max_layers, so it never grows)
  int max_layers = 0;      // growth limit (e.g. GL_MAX_ARRAY_TEXTURE_LAYERS)
  size_t max_bytes = 0;    // cap on bytes() (0 = none); the initial layers must fit under it
};

struct Slot {
  int size_class = -1;
  int layer = -1;
  int x = 0, y = 0;  // texel offset of the slot's square in its layer
  bool valid() const { return size_class >= 0 && layer >= 0; }
  bool operator==(const Slot&) const = default;
};

// What to bake: one instance seen from `eye`.
struct BakeInput {
  glm::vec3 eye{0.0f};
  InstanceGPU instance{};   // world placement of the instance used for the bake
  float radius = 1.0f;      // model-space bounding cylinder
  float height = 1.0f;
  // Model-space points whose convex hull holds the model (e.g. engine::Model::hull): the
  // frustum is fitted to them, which is tighter than the cylinder. Empty: fit the cylinder.
  std::span<const glm::vec3> hull;
};

// The baked quad in the model's own frame (relative to the cylinder centre, unscaled, yaw 0):
// draw it for any instance of the model by rotating/scaling these vectors.
struct BakedQuad {
  glm::vec3 offset{0.0f};     // quad centre relative to the cylinder centre
  glm::vec3 right{0.0f};      // half-width vector
  glm::vec3 up{0.0f};         // half-height vector
  glm::vec3 view_dir{0.0f};   // unit direction from the eye to the centre at bake time
  float distance = 0.0f;      // eye to centre, model units
  glm::vec4 cuts{2.0f};       // the octagon drawn (octagon_cuts); 2 everywhere: the whole quad
};

struct QuadDraw {
  Slot slot;
  glm::vec3 centre{0.0f};  // world
  glm::vec3 right{0.0f};   // world half-width vector
  glm::vec3 up{0.0f};      // world half-height vector
  float tint = 1.0f;
  float alpha = 1.0f;    // InstanceGPU::alpha: negative for a cross-fade's outgoing side
  glm::vec4 cuts{2.0f};  // BakedQuad::cuts
};

// The octagon that holds `points`, given in the quad's own coordinates (a, b) in [-1, 1]^2
// along its right and up vectors: the square cut by a+b <= x, a-b <= y, -a+b <= z, -a-b <= w
// (the returned vector), each pushed out by `margin`. Every value lies in [0, 2] (2: that
// corner is not cut) and neighbouring cuts sum to at least 2, so the octagon is convex with
// its eight vertices on the square's edges. No points (or none finite): the whole square.
glm::vec4 octagon_cuts(std::span<const glm::vec2> points, float margin);

// Quad shapes: the slot's square cut into kShapeRows bands from the bottom (texture row 0) up,
// at heights of the slot's choosing (multiples of 1/kShapeSteps: wherever the four bands
// together are smallest, e.g. a band for the bare trunk and three for the crown); band k is
// drawn only from spans[2k] to spans[2k + 1] (0 = the square's left edge, 255 its right; l >
// r: nothing in that band). Four bands, not more, and only on quads kShapeMinPx tall or more
// on screen: below that (and with 8 or 16 bands) the extra, thinner triangles cost llvmpipe
// more than the fill they save (docs/results.md, thirty-first run).
inline constexpr int kShapeRows = 4;
inline constexpr int kShapeSteps = 32;
inline constexpr float kShapeMinPx = 64.0f;
// Texels a shape keeps around every covered texel, across and along: what bilinear sampling of
// mip level 1 can reach (a level-1 texel spans two level-0 texels, its bilinear footprint one
// more on each side). Quads drawn at level 2 or coarser are drawn as octagons.
inline constexpr int kShapeMarginTexels = 3;
struct QuadShape {
  std::array<uint8_t, 2 * kShapeRows> spans{};  // band k across: spans[2k] to spans[2k + 1]
  std::array<uint8_t, kShapeRows - 1> splits{8, 16, 24};  // between bands, ascending
  // Band k runs from height edge(k) to edge(k + 1), in 1/kShapeSteps of the square.
  int edge(int k) const {
    return k <= 0 ? 0 : k >= kShapeRows ? kShapeSteps : int(splits[size_t(k - 1)]);
  }
  bool empty(int k) const { return spans[size_t(2 * k)] > spans[size_t(2 * k + 1)]; }
};
// A slot's shape as refine() read it, and whether it is drawn: only where it covers no more
// of the square than the octagon of the same bake (a round crown's octagon can be the tighter;
// measured, asking for a tenth less lost most of the gain on thesis-23k-160).
struct SlotShape {
  QuadShape bands{};
  float share = 1.0f;          // of the square
  float octagon_share = 1.0f;  // of the square, the octagon of the same bake
  bool drawn() const { return share <= octagon_share; }
};
// The fraction of the square that a shape and an octagon (octagon_cuts) cover.
float shape_share(const QuadShape& shape);
float octagon_share(const glm::vec4& cuts);
// The shape of a size x size RGBA8 square (rows bottom first, as GL reads them back): every
// texel with alpha > 0, widened by `margin` texels across and along, lies inside the span of
// each band its widened rows reach (rounded outwards to the 0-255 steps), and the splits are
// those that leave the least of the square inside (the equal quarters where none is smaller).
// No coverage, or rgba too short: every band empty.
QuadShape shape_spans(std::span<const uint8_t> rgba, int size, int margin);

// How a quad's texture is read, worked out once per quad on the CPU (the vertex shader passes it
// on; llvmpipe would otherwise redo it for every vertex, and draw() needs the level to choose
// a shape or the octagon). One mip level per quad, from its edges' lengths on screen at its
// centre: what textureQueryLod gives at the centre (the larger axis), without per-fragment
// derivatives, which cost llvmpipe about a tenth of the quads' time. Quads face the viewer and
// stay beyond the critical distance, so the level hardly varies across one.
struct QuadSampling {
  float px = 0.0f;      // the shorter half-edge on screen, pixels; 0 where the quad's centre
                        // or an edge's end is at or behind the eye (then lod 0, level 0)
  float lod = 0.0f;     // log2(texels / px), texels = half the slot's edge
  int level = 0;        // the mip level read: lod rounded, within [0, max_level]
  float dither = 1.0f;  // 0: covered texels cut at one half, 1: dithered throughout (kQuadFragment)
};
QuadSampling quad_sampling(const QuadDraw& q, int slot_size, int max_level,
                           const glm::mat4& view_proj, glm::vec2 viewport_px);

// World-space quad for an instance from a model-space BakedQuad.
QuadDraw place_quad(const BakedQuad& q, const InstanceGPU& inst, float model_height, Slot slot);

class ImpostorAtlas {
 public:
  ImpostorAtlas() = default;
  ImpostorAtlas(const ImpostorAtlas&) = delete;
  ImpostorAtlas& operator=(const ImpostorAtlas&) = delete;
  ~ImpostorAtlas();

  // `max_bytes` caps bytes() (0 = no cap); the initial layers must fit under it.
  bool init(const AtlasConfig& config, std::string& error);
  int class_count() const { return int(cfg_.sizes.size()); }
  int size_of(int size_class) const { return cfg_.sizes[size_t(size_class)]; }
  int layer_size() const { return cfg_.sizes.back(); }
  int layers() const { return layers_; }
  size_t bytes() const { return bytes_for(layers_); }  // GPU memory held
  size_t max_bytes() const { return cfg_.max_bytes; }
  size_t peak_bytes() const { return peak_bytes_; }
  uint64_t grows() const { return grows_; }  // times the array was reallocated (contents copied)

  // A free square of `size_class` (splitting a larger one, or growing the array under the cap);
  // invalid Slot when there is none.
  Slot allocate(int size_class);
  // allocate() would succeed.
  bool has_room(int size_class) const;
  void free(Slot slot);
  int used(int size_class) const;
  static size_t slot_bytes(int size);  // one square's memory, its mips (to 4x4) included
  // What `layers` layers of `layer_size` squares hold: the array with mips and the bake depth
  // buffer (none for 0 layers). bytes() is this for the current layers.
  static size_t layers_bytes(int size, int layers);

  BakedQuad bake(ForestRenderer& renderer, const GpuMesh& mesh, const BakeInput& in, Slot slot);
  // Several trees into one impostor (a cluster impostor): `in` describes the bounding cylinder
  // of them all (in.instance places it), the batches are drawn as given (their own tints).
  BakedQuad bake(ForestRenderer& renderer, std::span<const TreeBatch> batches, const BakeInput& in,
                 Slot slot);
  // Front to back to `eye`; screen-door alpha, depth written. Quads with a shape that are
  // drawn kShapeMinPx tall or more at mip level 0 or 1 go as shapes, the others as octagons.
  void draw(std::span<QuadDraw> quads, const glm::mat4& view_proj, const glm::vec3& eye);
  // Reads the shapes of slots baked since the last call (at most `max_slots` of them, oldest
  // first; the rest wait): call where no GL work is in flight, e.g. right after a glFinish, or
  // the readback waits for it. Returns how many it read. About 0.06 ms a slot on llvmpipe (one
  // level-0 readback); the default matches the planner's cap on bakes a frame, so no backlog
  // builds up.
  int refine(int max_slots = 64);
  // The slot's shape, once refine() has read it since its last bake.
  bool shape_of(Slot slot, SlotShape& out) const;
  size_t pending_shapes() const { return pending_.size(); }
  // Quads the last draw() drew as shapes (the rest as octagons).
  size_t last_shaped() const { return last_shaped_; }
  // Off: every quad is drawn as its octagon (for comparisons; shapes are still read).
  void enable_shapes(bool on) { shapes_on_ = on; }
  // Copies one mip level of a slot out, (size >> level)^2 RGBA texels (tests, debugging).
  void read_slot(Slot slot, std::vector<uint8_t>& rgba, int level = 0) const;
  // Mip levels of a size class's slots (down to 4x4).
  int levels_of(int size_class) const;

 private:
  struct Block {
    int layer = 0, x = 0, y = 0;
  };
  void build_mips(Slot slot);
  bool grow();
  int fit_layers(int wanted) const;  // at most wanted and max_layers, bytes under the cap
  void resize(int layers);  // keeps (copies) every existing layer, every level
  size_t bytes_for(int layers) const { return layers_bytes(layer_size(), layers); }
  void push_free(int size_class, int layer, int x, int y);
  bool pop_free(int size_class, Block& out);
  bool has_free(int size_class) const;
  void release();

  AtlasConfig cfg_;
  int layers_ = 0;
  std::vector<std::vector<Block>> free_;   // per class: stack of free squares (may be stale)
  std::unordered_set<uint64_t> free_set_;  // the free squares, by (class, layer, x, y)
  std::vector<int> used_;
  GLuint texture_ = 0;  // the array
  GLuint depth_ = 0;    // bake target depth, layer-sized
  GLuint fbo_ = 0;
  GLuint quad_prog_ = 0, mip_prog_ = 0;
  GLuint quad_vao_ = 0, quad_buf_ = 0;
  size_t quad_cap_ = 0;
  std::vector<glm::vec2> bake_points_;  // bake(): the hull's projections (kept: no allocation)
  std::unordered_map<uint64_t, SlotShape> shapes_;  // by slot: read since the last bake
  struct Pending {
    Slot slot;
    float octagon_share = 1.0f;
  };
  std::vector<Pending> pending_;          // baked, shape not read yet (oldest first)
  std::vector<uint8_t> refine_rgba_;      // refine(): one slot's texels
  std::vector<const SlotShape*> shaped_;  // draw(): each quad's shape, or none
  std::vector<QuadSampling> sampling_;    // draw(): each quad's
  std::vector<glm::vec4> quad_data_;      // draw(): the instance attributes (kept: no allocation)
  size_t last_shaped_ = 0;
  bool shapes_on_ = true;
  size_t peak_bytes_ = 0;
  uint64_t grows_ = 0;
};

}  // namespace canopy::gl
