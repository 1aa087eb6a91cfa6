#include "scene/placement.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "scene/terrain.hpp"

namespace cs = canopy::scene;

namespace {

cs::SpeciesSpec species(const char* name, std::uint32_t count, std::uint64_t seed) {
  cs::SpeciesSpec s;
  s.name = name;
  s.preset = "broadleaf";
  s.seed = seed;
  s.count = count;
  return s;
}

float required(const cs::Placement& p, std::size_t i, std::size_t j) {
  return 0.5f * (p.species[p.instances[i].model].spacing + p.species[p.instances[j].model].spacing);
}

void expect_spacing(const cs::Placement& p) {
  for (std::size_t i = 0; i < p.instances.size(); ++i)
    for (std::size_t j = i + 1; j < p.instances.size(); ++j) {
      const glm::vec3 d = p.instances[i].position - p.instances[j].position;
      ASSERT_GE(glm::length(glm::vec2(d.x, d.z)), required(p, i, j) * 0.9999f) << i << " " << j;
    }
}

TEST(Placement, DeterministicPerSeed) {
  const std::vector<cs::SpeciesSpec> sp{species("a", 300, 1), species("b", 200, 2)};
  const std::vector<cs::ModelBounds> b{{4.0f, 12.0f}, {3.0f, 15.0f}};
  const cs::Area area = cs::auto_area(sp, b);
  const cs::Placement p1 = cs::place_trees(sp, b, area, {}, 42),
                      p2 = cs::place_trees(sp, b, area, {}, 42);
  const cs::Placement p3 = cs::place_trees(sp, b, area, {}, 43);
  ASSERT_EQ(p1.instances.size(), 500u);
  ASSERT_EQ(p2.instances.size(), 500u);
  std::size_t same = 0;
  for (std::size_t i = 0; i < 500; ++i) {
    EXPECT_EQ(p1.instances[i].position, p2.instances[i].position);
    EXPECT_EQ(p1.instances[i].yaw_deg, p2.instances[i].yaw_deg);
    EXPECT_EQ(p1.instances[i].scale, p2.instances[i].scale);
    same += p1.instances[i].position == p3.instances[i].position;
  }
  EXPECT_LT(same, 5u);
}

TEST(Placement, MinimumSpacingCountsAttributesAndArea) {
  const std::vector<cs::SpeciesSpec> sp{species("a", 400, 1), species("b", 300, 2)};
  const std::vector<cs::ModelBounds> b{{5.0f, 12.0f}, {2.5f, 15.0f}};
  const cs::Area area = cs::auto_area(sp, b);
  const cs::Placement p = cs::place_trees(sp, b, area, {}, 7);
  ASSERT_EQ(p.instances.size(), 700u);
  ASSERT_EQ(p.cylinders.size(), 700u);
  EXPECT_FALSE(p.shrunk());
  EXPECT_FALSE(p.species[0].bridson);           // half the packing density: darts suffice
  EXPECT_FLOAT_EQ(p.species[0].spacing, 5.0f);  // radius * mean scale (1.0)
  EXPECT_FLOAT_EQ(p.species[1].spacing, 2.5f);
  expect_spacing(p);
  std::size_t per[2] = {0, 0};
  for (std::size_t i = 0; i < p.instances.size(); ++i) {
    const cs::Instance& in = p.instances[i];
    ++per[in.model];
    EXPECT_TRUE(area.contains({in.position.x, in.position.z}));
    EXPECT_EQ(in.position.y, 0.0f);
    EXPECT_GE(in.yaw_deg, 0.0f);
    EXPECT_LT(in.yaw_deg, 360.0f);
    EXPECT_GE(in.scale, 0.8f);
    EXPECT_LE(in.scale, 1.2f);
    const cs::Cylinder& c = p.cylinders[i];
    EXPECT_FLOAT_EQ(c.radius, b[in.model].radius * in.scale);
    EXPECT_FLOAT_EQ(c.height, b[in.model].height * in.scale);
    EXPECT_NEAR(c.centre.y - 0.5f * c.height, in.position.y, 1e-4f);
  }
  EXPECT_EQ(per[0], 400u);
  EXPECT_EQ(per[1], 300u);
  // Spread over the whole area, not a corner: each quadrant holds a fair share.
  int quadrant[4] = {0, 0, 0, 0};
  for (const auto& in : p.instances) ++quadrant[(in.position.x > 0) * 2 + (in.position.z > 0)];
  for (int q : quadrant) EXPECT_GT(q, 120);
}

TEST(Placement, ExplicitMinSpacingIsHonoured) {
  auto s = species("a", 100, 3);
  s.min_spacing = 9.0f;
  const cs::Placement p = cs::place_trees({s}, {{2.0f, 10.0f}}, {{-100, -100}, {100, 100}}, {}, 1);
  ASSERT_EQ(p.instances.size(), 100u);
  EXPECT_FLOAT_EQ(p.species[0].spacing, 9.0f);
  expect_spacing(p);
}

TEST(Placement, TooSmallAreaShrinksSpacingInsteadOfFailing) {
  const auto s = species("a", 500, 4);
  const cs::Area area{{-20, -20}, {20, 20}};  // 1600 m^2 cannot hold 500 trees 5 m apart
  const cs::Placement p = cs::place_trees({s}, {{5.0f, 10.0f}}, area, {}, 1);
  ASSERT_EQ(p.instances.size(), 500u);
  EXPECT_TRUE(p.shrunk());
  EXPECT_LT(p.species[0].spacing, 5.0f);
  EXPECT_FLOAT_EQ(p.species[0].requested_spacing, 5.0f);
  expect_spacing(p);
  for (const auto& in : p.instances) EXPECT_TRUE(area.contains({in.position.x, in.position.z}));
}

TEST(Placement, DenseFillUsesBridsonAndStillSpaces) {
  // With a small dart budget near the packing limit darts stall; Bridson fills the gaps.
  const auto s = species("a", 850, 5);
  const cs::Area area{{-50, -50}, {50, 50}};  // 10000 m^2, spacing 2.5 m: ~0.69 / s^2 is the limit
  cs::PlacementConfig few_darts;
  few_darts.darts_per_tree = 1;
  const cs::Placement p = cs::place_trees({s}, {{2.5f, 10.0f}}, area, {}, 9, few_darts);
  ASSERT_EQ(p.instances.size(), 850u);
  EXPECT_TRUE(p.species[0].bridson);
  EXPECT_FALSE(p.shrunk());
  EXPECT_FLOAT_EQ(p.species[0].spacing, 2.5f);
  expect_spacing(p);
}

TEST(Placement, TreesStandOnTheTerrain) {
  const cs::Terrain t({{200.0f, 200.0f}, 15.0f, 3, false});
  const auto s = species("a", 300, 6);
  const cs::Placement p = cs::place_trees(
      {s}, {{4.0f, 12.0f}}, t.area(), [&](float x, float z) { return t.height(x, z); }, 11);
  ASSERT_EQ(p.instances.size(), 300u);
  float lo = 1e9f, hi = -1e9f;
  for (std::size_t i = 0; i < p.instances.size(); ++i) {
    const auto& in = p.instances[i];
    EXPECT_FLOAT_EQ(in.position.y, t.height(in.position.x, in.position.z));
    EXPECT_NEAR(p.cylinders[i].centre.y - 0.5f * p.cylinders[i].height, in.position.y, 1e-4f);
    lo = std::min(lo, in.position.y);
    hi = std::max(hi, in.position.y);
  }
  EXPECT_GT(hi - lo, 2.0f);
}

TEST(Placement, MismatchedBoundsGiveNothing) {
  const cs::Placement p = cs::place_trees({species("a", 10, 1)}, {}, {{-10, -10}, {10, 10}}, {}, 1);
  EXPECT_TRUE(p.instances.empty());
}

}  // namespace

namespace {

TEST(Placement, ExtremeDemandInATinyAreaStaysFastAndSpaced) {
  auto s = species("a", 20000, 8);
  const cs::Area area{{-5, -5}, {5, 5}};  // 100 m^2 for 20000 trees of 4 m radius
  const cs::Placement p = cs::place_trees({s}, {{4.0f, 10.0f}}, area, {}, 2);
  ASSERT_EQ(p.instances.size(), 20000u);
  EXPECT_TRUE(p.shrunk());
  EXPECT_LT(p.species[0].spacing, 0.06f);
  // Spot-check spacing on a sample (all pairs would be 2e8).
  for (std::size_t i = 0; i < 200; ++i)
    for (std::size_t j = 0; j < p.instances.size(); ++j) {
      if (i == j) continue;
      const glm::vec3 d = p.instances[i].position - p.instances[j].position;
      ASSERT_GE(glm::length(glm::vec2(d.x, d.z)), p.species[0].spacing * 0.9999f);
    }
}

}  // namespace
