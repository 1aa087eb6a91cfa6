#include "scene/terrain.hpp"

#include <algorithm>
#include <cmath>

#include "scene/rng.hpp"

namespace canopy::scene {

namespace {

constexpr double kTwoPi = 6.283185307179586;

float fade(float t) {
  return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f);
}

glm::vec2 gradient(std::uint64_t seed, std::int64_t ix, std::int64_t iz) {
  const std::uint64_t key = (static_cast<std::uint64_t>(ix) << 32) ^ static_cast<std::uint32_t>(iz);
  const std::uint64_t h = mix_seed(seed, key);
  const double a = static_cast<double>(h >> 11) * 0x1.0p-53 * kTwoPi;
  return {static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))};
}

// 2-D gradient noise with unit gradients: |n| <= sqrt(0.5).
float gradient_noise(std::uint64_t seed, float x, float z) {
  const float fx = std::floor(x);
  const float fz = std::floor(z);
  const auto ix = static_cast<std::int64_t>(fx);
  const auto iz = static_cast<std::int64_t>(fz);
  const float dx = x - fx;
  const float dz = z - fz;
  const float n00 = glm::dot(gradient(seed, ix, iz), {dx, dz});
  const float n10 = glm::dot(gradient(seed, ix + 1, iz), {dx - 1.0f, dz});
  const float n01 = glm::dot(gradient(seed, ix, iz + 1), {dx, dz - 1.0f});
  const float n11 = glm::dot(gradient(seed, ix + 1, iz + 1), {dx - 1.0f, dz - 1.0f});
  const float u = fade(dx);
  const float v = fade(dz);
  return glm::mix(glm::mix(n00, n10, u), glm::mix(n01, n11, u), v);
}

}  // namespace

float fbm_noise(std::uint64_t seed, float x, float z, float wavelength, int octaves) {
  float sum = 0.0f;
  float norm = 0.0f;
  float amp = 1.0f;
  float freq = 1.0f / wavelength;
  for (int o = 0; o < octaves; ++o) {
    const std::uint64_t s = mix_seed(seed, static_cast<std::uint64_t>(o));
    sum += amp * gradient_noise(s, x * freq, z * freq);
    norm += amp;
    amp *= 0.5f;
    freq *= 2.0f;
  }
  return std::clamp(sum / norm * 1.41421356f, -1.0f, 1.0f);
}

Terrain::Terrain(const TerrainSpec& spec, const TerrainConfig& config) : spec_(spec) {
  const glm::vec2 size = glm::max(spec.size, glm::vec2(1.0f));
  const float extent = std::max(size.x, size.y);
  area_ = {-0.5f * size, 0.5f * size};
  wavelength_ =
      config.wavelength > 0.0f ? config.wavelength : std::clamp(extent / 3.0f, 20.0f, 200.0f);
  octaves_ = config.octaves > 0 ? config.octaves : 5;
  const float cell =
      config.cell_size > 0.0f ? config.cell_size : std::clamp(extent / 128.0f, 0.5f, 16.0f);
  nx_ = std::max(1, static_cast<int>(std::ceil(size.x / cell)));
  nz_ = std::max(1, static_cast<int>(std::ceil(size.y / cell)));
  cell_ = {size.x / static_cast<float>(nx_), size.y / static_cast<float>(nz_)};
  heights_.resize(static_cast<std::size_t>(nx_ + 1) * static_cast<std::size_t>(nz_ + 1));
  for (int j = 0; j <= nz_; ++j)
    for (int i = 0; i <= nx_; ++i)
      heights_[static_cast<std::size_t>(j) * (nx_ + 1) + i] =
          noise_height(area_.min.x + cell_.x * static_cast<float>(i),
                       area_.min.y + cell_.y * static_cast<float>(j));
  const auto [lo, hi] = std::minmax_element(heights_.begin(), heights_.end());
  min_h_ = *lo;
  max_h_ = *hi;
}

float Terrain::noise_height(float x, float z) const {
  if (spec_.relief <= 0.0f) return 0.0f;
  return 0.5f * spec_.relief * fbm_noise(spec_.seed, x, z, wavelength_, octaves_);
}

void Terrain::locate(float x, float z, int& i, int& j, float& u, float& v) const {
  const float gx = std::clamp((x - area_.min.x) / cell_.x, 0.0f, static_cast<float>(nx_));
  const float gz = std::clamp((z - area_.min.y) / cell_.y, 0.0f, static_cast<float>(nz_));
  i = std::min(static_cast<int>(gx), nx_ - 1);
  j = std::min(static_cast<int>(gz), nz_ - 1);
  u = gx - static_cast<float>(i);
  v = gz - static_cast<float>(j);
}

// Quads are split along the (i,j)-(i+1,j+1) diagonal, exactly as mesh() does.
float Terrain::height(float x, float z) const {
  int i = 0, j = 0;
  float u = 0.0f, v = 0.0f;
  locate(x, z, i, j, u, v);
  const float h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
  if (u >= v) return h00 + u * (h10 - h00) + v * (h11 - h10);
  return h00 + v * (h01 - h00) + u * (h11 - h01);
}

glm::vec3 Terrain::normal(float x, float z) const {
  int i = 0, j = 0;
  float u = 0.0f, v = 0.0f;
  locate(x, z, i, j, u, v);
  const float h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
  const float dhdx = (u >= v ? h10 - h00 : h11 - h01) / cell_.x;
  const float dhdz = (u >= v ? h11 - h10 : h01 - h00) / cell_.y;
  return glm::normalize(glm::vec3(-dhdx, 1.0f, -dhdz));
}

TerrainMesh Terrain::mesh() const {
  TerrainMesh m;
  const auto w = static_cast<std::uint32_t>(nx_ + 1);
  m.positions.reserve(heights_.size());
  m.normals.reserve(heights_.size());
  for (int j = 0; j <= nz_; ++j) {
    for (int i = 0; i <= nx_; ++i) {
      const int il = std::max(i - 1, 0), ir = std::min(i + 1, nx_);
      const int jl = std::max(j - 1, 0), jr = std::min(j + 1, nz_);
      const float dhdx = (at(ir, j) - at(il, j)) / (cell_.x * static_cast<float>(ir - il));
      const float dhdz = (at(i, jr) - at(i, jl)) / (cell_.y * static_cast<float>(jr - jl));
      m.positions.emplace_back(area_.min.x + cell_.x * static_cast<float>(i), at(i, j),
                               area_.min.y + cell_.y * static_cast<float>(j));
      m.normals.push_back(glm::normalize(glm::vec3(-dhdx, 1.0f, -dhdz)));
    }
  }
  m.indices.reserve(static_cast<std::size_t>(nx_) * nz_ * 6);
  for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(nz_); ++j) {
    for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(nx_); ++i) {
      const std::uint32_t a = j * w + i, b = a + 1, c = a + w, d = c + 1;  // 00, 10, 01, 11
      m.indices.insert(m.indices.end(), {a, d, b, a, c, d});
    }
  }
  return m;
}

}  // namespace canopy::scene
