// Seeded terrain heightfield: fbm of 2-D gradient noise with quintic fade (C2-smooth),
// sampled on a regular grid over the declared size (centred on the origin).
//
// USAGE  Terrain t(spec.terrain.value());  float y = t.height(x, z);  auto m = t.mesh();
// height(x, z) interpolates the grid over the SAME triangles that mesh() emits, so a trunk
// placed at height(x, z) touches the drawn ground exactly; it is continuous everywhere and
// clamps (x, z) to the area. Heights lie in [-relief/2, +relief/2] (relief bounds the
// peak-to-peak range). Same spec -> same heights on every machine (own integer hash).
// DOES NOT: erosion, textures, LOD of the terrain mesh. THREADS: const methods, any thread.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <vector>

#include "scene/bounds.hpp"
#include "scene/scene.hpp"

namespace canopy::scene {

struct TerrainConfig {
  float cell_size = 0.0f;   // grid spacing, m; 0: max(size)/128 clamped to [0.5, 16]
  float wavelength = 0.0f;  // largest feature, m; 0: max(size)/3 clamped to [20, 200]
  int octaves = 0;          // 0: 5
};

struct TerrainMesh {
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;      // unit, pointing up (y > 0)
  std::vector<std::uint32_t> indices;  // triangles, counter-clockwise seen from above
};

// Analytic fbm in [-1, 1]; exposed for tests.
float fbm_noise(std::uint64_t seed, float x, float z, float wavelength, int octaves);

class Terrain {
 public:
  explicit Terrain(const TerrainSpec& spec, const TerrainConfig& config = {});

  float height(float x, float z) const;
  glm::vec3 normal(float x, float z) const;    // of the triangle under (x, z)
  float noise_height(float x, float z) const;  // analytic, not grid-interpolated
  Area area() const { return area_; }
  float min_height() const { return min_h_; }
  float max_height() const { return max_h_; }
  int cells_x() const { return nx_; }
  int cells_z() const { return nz_; }
  const TerrainSpec& spec() const { return spec_; }
  TerrainMesh mesh() const;

 private:
  float at(int i, int j) const { return heights_[static_cast<std::size_t>(j) * (nx_ + 1) + i]; }
  void locate(float x, float z, int& i, int& j, float& u, float& v) const;

  TerrainSpec spec_;
  Area area_;
  float wavelength_ = 0.0f;
  int octaves_ = 0;
  int nx_ = 1;
  int nz_ = 1;
  glm::vec2 cell_{1.0f};
  std::vector<float> heights_;  // (nx+1) * (nz+1), row-major in z
  float min_h_ = 0.0f;
  float max_h_ = 0.0f;
};

}  // namespace canopy::scene
