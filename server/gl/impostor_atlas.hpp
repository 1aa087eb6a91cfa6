// canopy::gl::ImpostorAtlas — impostor textures: bake, mipmap, draw.
//
// PURPOSE
//   Texture memory for impostors as one GL_TEXTURE_2D_ARRAY per size class (e.g. 32..256 px
//   squares): a slot is (class, layer), never one texture per impostor (thesis 8.5). Baking aims a
//   camera from the viewer at the tree's bounding cylinder with a frustum fitted tightly to the
//   cylinder's projected extent (one empty texel of padding on every side against bleeding),
//   renders with the true-geometry shader into the slot, then builds the slot's mip chain by
//   averaging premultiplied colour (mean alpha = covered fraction, so coverage survives
//   minification). Drawing blends premultiplied quads back to front over the opaque scene.
// USAGE
//   ImpostorAtlas atlas; atlas.init({{64, 16, 512}, {128, 16, 256}, {256, 8, 64}}, err);
//   Slot s = atlas.allocate(1);                                   // {-1,-1} when full
//   BakedQuad q = atlas.bake(renderer, mesh, bake_input, s);      // q is in MODEL space
//   atlas.draw(quads, view_proj);                                  // after the opaque pass
// DOES NOT
//   Decide which slot holds what or when to re-bake (that is the impostor policy's cache and
//   planner), or evict anything. Layers are handed out by index; the caller tracks their use.
// THREADING
//   Render thread only.
#pragma once

#include <epoxy/gl.h>

#include <glm/glm.hpp>
#include <span>
#include <string>
#include <vector>

#include "gl/mesh.hpp"
#include "gl/renderer.hpp"

namespace canopy::gl {

struct SizeClass {
  int size = 0;        // texels per side (power of two)
  int layers = 0;      // slots allocated up front
  int max_layers = 0;  // the array grows (doubling, contents copied) up to this; 0 = layers
};

struct Slot {
  int size_class = -1;
  int layer = -1;
  bool valid() const { return size_class >= 0 && layer >= 0; }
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
};

struct QuadDraw {
  Slot slot;
  glm::vec3 centre{0.0f};  // world
  glm::vec3 right{0.0f};   // world half-width vector
  glm::vec3 up{0.0f};      // world half-height vector
  float tint = 1.0f;
  float alpha = 1.0f;
};

// World-space quad for an instance from a model-space BakedQuad.
QuadDraw place_quad(const BakedQuad& q, const InstanceGPU& inst, float model_height, Slot slot);

class ImpostorAtlas {
 public:
  ImpostorAtlas() = default;
  ImpostorAtlas(const ImpostorAtlas&) = delete;
  ImpostorAtlas& operator=(const ImpostorAtlas&) = delete;
  ~ImpostorAtlas();

  bool init(const std::vector<SizeClass>& classes, std::string& error);
  const std::vector<SizeClass>& classes() const { return classes_; }
  size_t bytes() const;                   // texture memory held, mips included
  // A free layer of `size_class` (growing its array when allowed); invalid Slot when full.
  Slot allocate(int size_class);
  void free(Slot slot);
  int used(int size_class) const;
  static size_t slot_bytes(int size);     // one slot's memory, mips included

  BakedQuad bake(ForestRenderer& renderer, const GpuMesh& mesh, const BakeInput& in, Slot slot);
  // Sorts by distance to `eye` (far first) and draws blended quads; depth test on, no writes.
  void draw(std::span<QuadDraw> quads, const glm::mat4& view_proj, const glm::vec3& eye);
  // Copies one slot's level 0 out (tests, debugging).
  void read_slot(Slot slot, std::vector<uint8_t>& rgba) const;

 private:
  void build_mips(Slot slot);
  bool grow(int size_class);
  void release();

  std::vector<std::vector<int>> free_;  // free layers per class
  std::vector<int> used_;
  std::vector<SizeClass> classes_;
  std::vector<GLuint> textures_;  // one array texture per class
  std::vector<GLuint> depth_;     // one depth renderbuffer per class (bake target)
  GLuint fbo_ = 0;
  GLuint quad_prog_ = 0, mip_prog_ = 0;
  GLuint quad_vao_ = 0, quad_buf_ = 0;
  size_t quad_cap_ = 0;
};

}  // namespace canopy::gl
