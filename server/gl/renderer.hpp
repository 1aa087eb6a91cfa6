// canopy::gl::ForestRenderer — the thin GL layer that draws a planned frame.
//
// PURPOSE
//   Draws trees as true geometry (instanced, per model LOD: wood + leaves), the terrain when the
//   scene asks for it, and impostor quads (see impostor_atlas.hpp), into a Framebuffer. One fixed
//   light straight from above plus hemispheric ambient: both are invariant under rotation about
//   +Y, so an impostor baked for one instance is correctly lit for every instance of its model.
// USAGE
//   ForestRenderer r; if (!r.init(err)) ...;
//   r.begin(fb, view, proj, eye);                  // clears to the sky colour
//   r.draw_trees(batches);                         // opaque true geometry
//   atlas.draw(quads, view_proj, eye);             // impostor quads, alpha-tested, front to back
//   r.draw_terrain(terrain, tiles);                // optional: the tiles the caller culled; last,
//                                                  // so the ground under the trees is not shaded
// DOES NOT
//   Decide anything (which trees are true or impostored is the planner's job), cull (the
//   caller picks the trees and the terrain tiles: the terrain is cut into tiles at upload so
//   that the engine can skip those outside the view, because llvmpipe pays for every triangle
//   submitted, visible or not), or read pixels back (readback.hpp). No state leaks between
//   frames except GL bindings.
// THREADING
//   Render thread only (the thread owning the Context).
#pragma once

#include <epoxy/gl.h>

#include <cstdint>
#include <glm/glm.hpp>
#include <span>
#include <string>
#include <vector>

#include "gl/mesh.hpp"
#include "gl/shader.hpp"

namespace canopy::gl {

inline constexpr glm::vec3 kSkyColour{0.62f, 0.76f, 0.92f};

// GLSL shared by the fragment shaders that fade by screen-door transparency (trees and
// impostor quads): interleaved gradient noise in [0,1) per pixel. A cross-fade draws the
// incoming representation with alpha a and the outgoing one with -(1 - a): a negative alpha
// takes the complementary noise (fade_noise), so the two keep disjoint sets of pixels and
// every pixel shows one of them. With one noise for both, neither showed on a fraction
// min(a, 1 - a) of the pixels: a tree half way through a fade let the sky through.
inline constexpr const char* kScreenDoorGlsl = R"(
float screen_door_noise() {
  return fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
}
float fade_noise(float signed_alpha) {
  float n = screen_door_noise();
  return signed_alpha < 0.0 ? 1.0 - n : n;
}
)";

struct TreeBatch {
  const GpuMesh* mesh = nullptr;
  std::span<const InstanceGPU> instances;
};

struct TerrainArrays {
  std::span<const VertexPN> vertices;
  std::span<const uint32_t> indices;
};

class GpuTerrain {
 public:
  GpuTerrain() = default;
  explicit GpuTerrain(const TerrainArrays& arrays);
  GpuTerrain(GpuTerrain&&) noexcept;
  GpuTerrain& operator=(GpuTerrain&&) noexcept;
  GpuTerrain(const GpuTerrain&) = delete;
  GpuTerrain& operator=(const GpuTerrain&) = delete;
  ~GpuTerrain();
  GLuint vao() const { return vao_; }
  GLsizei count() const { return count_; }  // indices, all tiles
  // Triangles are grouped by the kTiles x kTiles cell of the XZ bounds their centroid falls in;
  // each tile's indices are contiguous, with the box of its vertices for culling.
  static constexpr int kTiles = 8;
  struct Tile {
    glm::vec3 lo{0.0f}, hi{0.0f};
    GLsizei first = 0, count = 0;  // in indices
  };
  const std::vector<Tile>& tiles() const { return tiles_; }
  GLuint shadow() const { return shadow_; }           // 0: no shadows
  glm::vec2 shadow_size() const { return shadow_size_; }  // metres covered, centred on the origin

 private:
  friend class ForestRenderer;
  void release();
  GLuint vao_ = 0, vbo_ = 0, ibo_ = 0;
  GLsizei count_ = 0;
  std::vector<Tile> tiles_;
  GLuint shadow_ = 0;
  glm::vec2 shadow_size_{0.0f};
};

// Shading constants shared by the tree shader and impostor baking (so both look the same).
struct TreeShading {
  glm::vec3 wood{0.36f, 0.25f, 0.16f};
  glm::vec3 leaves{0.20f, 0.42f, 0.14f};
};

class ForestRenderer {
 public:
  ForestRenderer() = default;
  ForestRenderer(const ForestRenderer&) = delete;
  ForestRenderer& operator=(const ForestRenderer&) = delete;
  ~ForestRenderer();

  bool init(std::string& error);
  // Binds fb, clears colour (sky, or transparent for impostor baking) and depth.
  void begin(const Framebuffer& fb, const glm::mat4& view, const glm::mat4& proj,
             bool transparent = false);
  // Renders into the width x height rectangle at (x, y) of `fbo` (cleared; nothing outside it
  // is touched).
  void begin_target(GLuint fbo, int width, int height, const glm::mat4& view,
                    const glm::mat4& proj, bool transparent = false, int x = 0, int y = 0);
  // The listed terrain tiles (indices into terrain.tiles(), ascending; neighbours are merged
  // into one range of a single multi-draw). Out-of-range indices are ignored.
  void draw_terrain(const GpuTerrain& terrain, std::span<const std::uint32_t> tiles);
  // Tree shadows on the ground under the fixed light from straight above: the batches seen
  // orthographically from above, over `size` metres centred on the origin, into a
  // texels x texels coverage texture (mipmapped: the ground reads one level picked by distance,
  // at least level 1, a soft shadow) that
  // draw_terrain then darkens the ground with. Static scene, fixed light: done once.
  bool render_ground_shadow(GpuTerrain& terrain, glm::vec2 size, std::span<const TreeBatch> batches,
                            int texels, std::string& error);
  // Uploads all batches' instances once, then two draws (wood, leaves) per batch.
  void draw_trees(std::span<const TreeBatch> batches);
  size_t triangles_drawn() const { return triangles_; }
  // Of those, terrain triangles (the tiles drawn).
  size_t terrain_triangles_drawn() const { return terrain_triangles_; }
  const TreeShading& shading() const { return shading_; }

 private:
  GLuint tree_prog_ = 0, terrain_prog_ = 0;
  GLuint instance_buf_ = 0;
  size_t instance_cap_ = 0;
  glm::mat4 view_proj_{1.0f};
  glm::vec3 eye_{0.0f};  // camera position of the current target (for distance-based LODs)
  size_t triangles_ = 0, terrain_triangles_ = 0;
  std::vector<GLsizei>
      tile_count_;  // draw_terrain's multi-draw ranges (kept: no per-frame allocation)
  std::vector<const void*> tile_first_;
  TreeShading shading_;
  std::vector<InstanceGPU> staging_;
};

}  // namespace canopy::gl
