#include "scene/terrain.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "scene/rng.hpp"

namespace cs = canopy::scene;

namespace {

cs::TerrainSpec spec(std::uint64_t seed = 5, float relief = 12.0f) {
  return {{400.0f, 300.0f}, relief, seed, true};
}

TEST(Terrain, DeterministicPerSeedAndDifferentAcrossSeeds) {
  const cs::Terrain a(spec(5)), b(spec(5)), c(spec(6));
  cs::Rng rng(1);
  int differ = 0;
  for (int i = 0; i < 500; ++i) {
    const auto x = static_cast<float>(rng.uniform(-200, 200)),
               z = static_cast<float>(rng.uniform(-150, 150));
    EXPECT_EQ(a.height(x, z), b.height(x, z));
    differ += std::abs(a.height(x, z) - c.height(x, z)) > 1e-3f;
  }
  EXPECT_GT(differ, 400);
}

TEST(Terrain, HeightsStayWithinHalfReliefAndUseTheRange) {
  const cs::Terrain t(spec());
  EXPECT_GE(t.min_height(), -6.0f);
  EXPECT_LE(t.max_height(), 6.0f);
  EXPECT_GT(t.max_height() - t.min_height(), 3.0f);  // actually uneven
  const cs::Terrain flat(spec(5, 0.0f));
  EXPECT_EQ(flat.height(12.0f, -40.0f), 0.0f);
  EXPECT_EQ(flat.min_height(), flat.max_height());
}

TEST(Terrain, ContinuousAndCloseToTheAnalyticNoise) {
  const cs::Terrain t(spec());
  cs::Rng rng(2);
  for (int i = 0; i < 2000; ++i) {
    const auto x = static_cast<float>(rng.uniform(-199, 199)),
               z = static_cast<float>(rng.uniform(-149, 149));
    const float h = t.height(x, z);
    // Lipschitz: a step of 1 cm never jumps more than a few cm (slopes are gentle).
    EXPECT_LT(std::abs(t.height(x + 0.01f, z) - h), 0.05f);
    EXPECT_LT(std::abs(t.height(x, z + 0.01f) - h), 0.05f);
    EXPECT_LT(std::abs(t.noise_height(x, z) - h), 0.25f);
  }
}

TEST(Terrain, HeightClampsOutsideTheArea) {
  const cs::Terrain t(spec());
  EXPECT_EQ(t.height(1000.0f, 0.0f), t.height(200.0f, 0.0f));
  EXPECT_EQ(t.height(-30.0f, -900.0f), t.height(-30.0f, -150.0f));
}

TEST(Terrain, MeshMatchesHeightAndFacesUp) {
  const cs::Terrain t(spec(), {8.0f, 0.0f, 0});
  const cs::TerrainMesh m = t.mesh();
  const std::size_t w = static_cast<std::size_t>(t.cells_x()) + 1,
                    h = static_cast<std::size_t>(t.cells_z()) + 1;
  ASSERT_EQ(m.positions.size(), w * h);
  ASSERT_EQ(m.normals.size(), w * h);
  ASSERT_EQ(m.indices.size(), static_cast<std::size_t>(t.cells_x()) * t.cells_z() * 6);
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    EXPECT_NEAR(m.positions[i].y, t.height(m.positions[i].x, m.positions[i].z), 1e-4f);
    EXPECT_NEAR(glm::length(m.normals[i]), 1.0f, 1e-5f);
    EXPECT_GT(m.normals[i].y, 0.5f);
  }
  for (std::size_t k = 0; k < m.indices.size(); k += 3) {
    ASSERT_LT(m.indices[k + 2], m.positions.size());
    const glm::vec3 a = m.positions[m.indices[k]], b = m.positions[m.indices[k + 1]],
                    c = m.positions[m.indices[k + 2]];
    const glm::vec3 n = glm::cross(b - a, c - a);
    EXPECT_GT(n.y, 0.0f);  // counter-clockwise seen from above
    // Centroid of every triangle lies on height(): the drawn ground and tree bases agree.
    const glm::vec3 g = (a + b + c) / 3.0f;
    EXPECT_NEAR(g.y, t.height(g.x, g.z), 1e-3f);
  }
}

TEST(Terrain, FbmNoiseIsBoundedAndSmooth) {
  cs::Rng rng(3);
  for (int i = 0; i < 5000; ++i) {
    const auto x = static_cast<float>(rng.uniform(-1000, 1000)),
               z = static_cast<float>(rng.uniform(-1000, 1000));
    const float n = cs::fbm_noise(9, x, z, 100.0f, 5);
    EXPECT_LE(std::abs(n), 1.0f);
    EXPECT_LT(std::abs(cs::fbm_noise(9, x + 0.001f, z, 100.0f, 5) - n), 1e-3f);
  }
}

}  // namespace
