// Forest builds exactly what a scene declares: no GL needed.
#include "engine/forest.hpp"

#include <gtest/gtest.h>

namespace canopy::engine {
namespace {

TEST(Forest, BuildsOnlyTheDeclaredSpecies) {
  std::string err;
  auto f = Forest::from_text(R"({"seed": 3, "species": [
      {"name": "a", "preset": "thesis-4k", "seed": 1, "count": 7, "lods": 2},
      {"name": "b", "preset": "conifer", "seed": 2, "count": 5, "detail": 0.5}]})", err);
  ASSERT_TRUE(f) << err;
  ASSERT_EQ(f->models().size(), 2u);
  EXPECT_EQ(f->models()[0].species, "a");
  EXPECT_EQ(f->models()[0].tree.lods.size(), 2u);
  EXPECT_EQ(f->models()[1].tree.lods.size(), 3u) << "default: 3 LODs";
  EXPECT_EQ(f->instances().size(), 12u);
  EXPECT_FALSE(f->layout().terrain.has_value()) << "no terrain declared, none built";
  size_t of_a = 0;
  for (const auto& i : f->instances()) of_a += i.model == 0;
  EXPECT_EQ(of_a, 7u);
  EXPECT_EQ(f->models()[0].tree.lods[0].triangles(), 4254u) << "the thesis's small test model";
}

TEST(Forest, LodQualityFallsWithTriangles) {
  std::string err;
  auto f = Forest::from_text(
      R"({"seed": 1, "species": [{"name": "t", "preset": "broadleaf", "seed": 9, "count": 1, "lods": 4}]})",
      err);
  ASSERT_TRUE(f) << err;
  const auto& q = f->models()[0].lod_quality;
  ASSERT_EQ(q.size(), 4u);
  EXPECT_FLOAT_EQ(q[0], 1.0f);
  for (size_t i = 1; i < q.size(); ++i) {
    EXPECT_LT(q[i], q[i - 1]);
    EXPECT_GT(q[i], 0.0f);
  }
}

TEST(Forest, TerrainOnlyWhenDeclaredAndTreesStandOnIt) {
  std::string err;
  auto f = Forest::from_text(R"({"seed": 4, "terrain": {"size": [60, 60], "relief": 10},
      "species": [{"name": "t", "preset": "thesis-4k", "seed": 1, "count": 20}]})", err);
  ASSERT_TRUE(f) << err;
  ASSERT_TRUE(f->layout().terrain.has_value());
  for (const auto& i : f->instances())
    EXPECT_NEAR(i.position.y, f->layout().ground(i.position.x, i.position.z), 1e-3f);
}

TEST(Forest, BadScenesAreClearErrors) {
  std::string err;
  EXPECT_FALSE(Forest::from_text(R"({"seed": 1, "species": [{"name": "t", "preset": "palm",
      "seed": 1, "count": 1}]})", err));
  EXPECT_NE(err.find("preset"), std::string::npos) << err;
  EXPECT_FALSE(Forest::from_text("{not json", err));
  EXPECT_FALSE(err.empty());
  EXPECT_FALSE(Forest::load("/nonexistent/scene.json", err));
  EXPECT_NE(err.find("/nonexistent/scene.json"), std::string::npos) << err;
}

TEST(Forest, VisibleIsConservativeAndTintIsBounded) {
  std::string err;
  auto f = Forest::from_text(
      R"({"seed": 2, "species": [{"name": "t", "preset": "thesis-4k", "seed": 1, "count": 50}]})", err);
  ASSERT_TRUE(f) << err;
  scene::Camera up;
  up.pos = {0, 500, 0};
  up.pitch = 89;  // looking straight up from high above: nothing to see
  std::vector<uint32_t> vis;
  f->visible(scene::Frustum::from_camera(up, 4.0f / 3.0f, kNearPlane, kFarPlane), vis);
  EXPECT_TRUE(vis.empty());
  scene::Camera down = up;
  down.pitch = -89;
  down.fov = 120;
  f->visible(scene::Frustum::from_camera(down, 4.0f / 3.0f, kNearPlane, kFarPlane), vis);
  EXPECT_EQ(vis.size(), 50u) << "looking down on the whole forest from 500 m";
  for (uint32_t i = 0; i < 1000; ++i) {
    EXPECT_GE(Forest::tint_of(i), 0.85f);
    EXPECT_LE(Forest::tint_of(i), 1.15f);
  }
}

}  // namespace
}  // namespace canopy::engine

namespace canopy::engine {
namespace {

TEST(SupportPoints, ApproximateTheHullFromInside) {
  std::string err;
  auto f = Forest::from_text(
      R"({"seed": 1, "species": [{"name": "t", "preset": "broadleaf", "seed": 4, "count": 1}]})", err);
  ASSERT_TRUE(f) << err;
  const Model& m = f->models()[0];
  std::vector<glm::vec3> all;
  for (const auto* p : {&m.tree.lods[0].wood, &m.tree.lods[0].leaves})
    for (const auto& v : p->vertices) all.emplace_back(v.position[0], v.position[1], v.position[2]);
  ASSERT_FALSE(m.hull.empty());
  EXPECT_LE(m.hull.size(), 256u);
  EXPECT_LT(m.hull.size() * 20, all.size()) << "a small subset";
  const float extent = 2.0f * m.tree.bounds.radius + m.tree.bounds.height;
  uint32_t s = 99;
  for (int k = 0; k < 500; ++k) {  // random directions: the hull's support is within 1 %
    auto r = [&] { return float((s = s * 1664525u + 1013904223u) >> 8) / float(1u << 24) - 0.5f; };
    const glm::vec3 d = glm::normalize(glm::vec3(r(), r(), r()));
    float best_all = -1e30f, best_hull = -1e30f;
    for (const auto& p : all) best_all = std::max(best_all, glm::dot(p, d));
    for (const auto& p : m.hull) best_hull = std::max(best_hull, glm::dot(p, d));
    EXPECT_LE(best_hull, best_all + 1e-4f);
    EXPECT_GE(best_hull, best_all - 0.01f * extent);
  }
  EXPECT_TRUE(support_points({}).empty());
}

}  // namespace
}  // namespace canopy::engine
