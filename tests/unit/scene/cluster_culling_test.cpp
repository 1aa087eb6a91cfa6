#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "scene/cluster.hpp"
#include "scene/culling.hpp"
#include "scene/placement.hpp"
#include "scene/rng.hpp"
#include "scene/terrain.hpp"

namespace cs = canopy::scene;

namespace {

std::vector<cs::Cylinder> forest(std::uint32_t n, std::uint64_t seed,
                                 cs::Area* area_out = nullptr) {
  cs::SpeciesSpec a, b;
  a.name = "a";
  a.count = n / 2;
  a.seed = 1;
  b.name = "b";
  b.count = n - n / 2;
  b.seed = 2;
  b.scale = {0.5f, 1.6f};
  const std::vector<cs::ModelBounds> bounds{{4.0f, 14.0f}, {2.5f, 19.0f}};
  const cs::Area area = cs::auto_area({a, b}, bounds);
  const cs::Terrain t({area.size(), 10.0f, seed, false});
  if (area_out) *area_out = area;
  return cs::place_trees(
             {a, b}, bounds, area, [&](float x, float z) { return t.height(x, z); }, seed)
      .cylinders;
}

TEST(Cluster, EveryInstanceInExactlyOneClusterAndBoundsContainMembers) {
  const auto cyl = forest(2000, 3);
  const cs::Clustering c = cs::cluster_instances(cyl, {0, 0, 5});
  ASSERT_EQ(c.assignment.size(), cyl.size());
  EXPECT_LE(c.clusters.size(), 45u);  // k = round(sqrt(2000)) = 45
  EXPECT_GE(c.clusters.size(), 40u);
  std::vector<int> seen(cyl.size(), 0);
  for (std::size_t k = 0; k < c.clusters.size(); ++k) {
    const cs::Cluster& cl = c.clusters[k];
    ASSERT_FALSE(cl.members.empty());
    for (std::uint32_t m : cl.members) {
      ++seen[m];
      EXPECT_EQ(c.assignment[m], k);
      const cs::Aabb b = cs::aabb_of(cyl[m]);
      EXPECT_TRUE(glm::all(glm::greaterThanEqual(b.min, cl.box.min)) &&
                  glm::all(glm::lessThanEqual(b.max, cl.box.max)));
      EXPECT_LE(cs::farthest_distance(cl.sphere.centre, cyl[m]), cl.sphere.radius);
    }
  }
  for (int s : seen) ASSERT_EQ(s, 1);
}

TEST(Cluster, ConvergedClustersAreVoronoiCellsOfTheirMeans) {
  const auto cyl = forest(1500, 4);
  const cs::Clustering c = cs::cluster_instances(cyl, {0, 200, 1});
  ASSERT_TRUE(c.converged);
  for (const cs::Cluster& cl : c.clusters) {
    glm::dvec3 sum(0.0);
    for (std::uint32_t m : cl.members) sum += glm::dvec3(cyl[m].centre);
    const glm::vec3 avg(sum / static_cast<double>(cl.members.size()));
    EXPECT_LT(glm::length(avg - cl.mean), 1e-3f);
  }
  for (std::size_t i = 0; i < cyl.size(); ++i) {
    const float own = glm::length(cyl[i].centre - c.clusters[c.assignment[i]].mean);
    for (const cs::Cluster& cl : c.clusters)
      EXPECT_GE(glm::length(cyl[i].centre - cl.mean), own - 1e-3f);
  }
}

TEST(Cluster, DeterministicPerSeedAndExplicitK) {
  const auto cyl = forest(800, 5);
  const cs::Clustering a = cs::cluster_instances(cyl, {10, 0, 9}),
                       b = cs::cluster_instances(cyl, {10, 0, 9});
  EXPECT_EQ(a.assignment, b.assignment);
  EXPECT_EQ(a.clusters.size(), 10u);
  const cs::Clustering one = cs::cluster_instances(cyl, {1, 0, 9});
  ASSERT_EQ(one.clusters.size(), 1u);
  EXPECT_EQ(one.clusters[0].members.size(), cyl.size());
  EXPECT_TRUE(cs::cluster_instances({}, {}).clusters.empty());
}

cs::Camera random_camera(cs::Rng& rng, const cs::Area& area) {
  cs::Camera c;
  const glm::vec2 lo = area.min - 0.3f * area.size(), hi = area.max + 0.3f * area.size();
  c.pos = {static_cast<float>(rng.uniform(static_cast<double>(lo.x), static_cast<double>(hi.x))),
           static_cast<float>(rng.uniform(-5, 40)),
           static_cast<float>(rng.uniform(static_cast<double>(lo.y), static_cast<double>(hi.y)))};
  c.yaw = static_cast<float>(rng.uniform(0, 360));
  c.pitch = static_cast<float>(rng.uniform(-70, 70));
  c.fov = static_cast<float>(rng.uniform(25, 110));
  return c;
}

struct View {
  cs::Camera cam;
  float aspect, near_plane, far_plane;
};

View random_view(cs::Rng& rng, const cs::Area& area) {
  return {random_camera(rng, area), static_cast<float>(rng.uniform(0.5, 2.5)),
          static_cast<float>(rng.uniform(0.1, 2.0)), static_cast<float>(rng.uniform(40, 400))};
}

TEST(Culling, ClusteredEqualsBruteForceOverManyCameras) {
  cs::Area area;
  const auto cyl = forest(2000, 6, &area);
  const cs::Clustering clusters = cs::cluster_instances(cyl, {0, 0, 2});
  const cs::Culler culler(cyl, clusters);
  cs::Rng rng(77);
  std::size_t visible = 0, culled = 0;
  for (int k = 0; k < 1000; ++k) {
    const View v = random_view(rng, area);
    const cs::Frustum f = cs::Frustum::from_camera(v.cam, v.aspect, v.near_plane, v.far_plane);
    const auto fast = culler.visible(f);
    const auto brute = cs::cull_brute_force(f, cyl);
    ASSERT_EQ(fast, brute) << "camera " << k;
    visible += fast.size();
    culled += cyl.size() - fast.size();
  }
  // The test must mean something: most trees are culled on average, and many are seen.
  EXPECT_GT(culled, visible);
  EXPECT_GT(visible, 1000u * 50u);
}

// Independent check against glm's projection: any sample point of a cylinder that lands in
// the clip volume means the tree is visible, and the culler must keep it.
TEST(Culling, NeverDropsATreeWhoseSurfaceProjectsOnScreen) {
  cs::Area area;
  const auto cyl = forest(2000, 8, &area);
  const cs::Clustering clusters = cs::cluster_instances(cyl, {0, 0, 3});
  const cs::Culler culler(cyl, clusters);
  cs::Rng rng(99);
  std::size_t checked = 0;
  for (int k = 0; k < 300; ++k) {
    const View v = random_view(rng, area);
    const glm::mat4 vp = v.cam.projection(v.aspect, v.near_plane, v.far_plane) * v.cam.view();
    const auto kept =
        culler.visible(cs::Frustum::from_camera(v.cam, v.aspect, v.near_plane, v.far_plane));
    for (std::size_t i = 0; i < cyl.size(); ++i) {
      bool on_screen = false;
      for (int ring = 0; ring < 5 && !on_screen; ++ring) {
        const float y = cyl[i].centre.y + cyl[i].height * (static_cast<float>(ring) / 4.0f - 0.5f);
        for (int s = 0; s < 12 && !on_screen; ++s) {
          const float a = 6.2831853f * static_cast<float>(s) / 12.0f;
          const glm::vec4 p = vp * glm::vec4(cyl[i].centre.x + cyl[i].radius * std::cos(a), y,
                                             cyl[i].centre.z + cyl[i].radius * std::sin(a), 1.0f);
          on_screen =
              p.w > 0.0f && std::abs(p.x) <= p.w && std::abs(p.y) <= p.w && std::abs(p.z) <= p.w;
        }
      }
      if (!on_screen) continue;
      ++checked;
      ASSERT_TRUE(std::binary_search(kept.begin(), kept.end(), static_cast<std::uint32_t>(i)))
          << "camera " << k << " dropped visible tree " << i;
    }
  }
  EXPECT_GT(checked, 10000u);
}

TEST(Culling, FrustumPlanesMatchTheCameraBasis) {
  cs::Camera c;
  c.pos = {1, 2, 3};
  c.yaw = 90.0f;  // looks toward -X
  c.fov = 60.0f;
  const cs::Frustum f = cs::Frustum::from_camera(c, 1.0f, 0.5f, 100.0f);
  const cs::Cylinder ahead{{-20, 2, 3}, 1, 2}, behind{{30, 2, 3}, 1, 2},
      far_away{{-200, 2, 3}, 1, 2};
  const cs::Cylinder side{{-20, 2, 40}, 1, 2}, straddle_near{{1, 2, 3}, 1, 2};
  EXPECT_FALSE(cs::outside(f, ahead));
  EXPECT_TRUE(cs::outside(f, behind));
  EXPECT_TRUE(cs::outside(f, far_away));
  EXPECT_TRUE(cs::outside(f, side));
  EXPECT_FALSE(cs::outside(f, straddle_near));  // crosses the near plane
  for (const cs::Plane& p : f.planes) EXPECT_NEAR(glm::length(p.normal), 1.0f, 1e-5f);
}

TEST(Culling, BoxAgainstPlaneAndFrustum) {
  // Plane x >= 2 (normal +X, d = -2); box [0,4] x [0,1] x [0,1]: centre x = 2, half 2, so its
  // farthest-inside corner is 2 in front; moved to [-5,-1] it is 3 behind.
  const cs::Plane px{{1, 0, 0}, -2.0f};
  EXPECT_FLOAT_EQ(cs::max_distance(px, cs::Aabb{{0, 0, 0}, {4, 1, 1}}), 2.0f);
  EXPECT_FLOAT_EQ(cs::max_distance(px, cs::Aabb{{-5, 0, 0}, {-1, 1, 1}}), -3.0f);
  // A tilted plane: normal (0.6, 0.8, 0), d = 0; box [-1,1]^3: 0 + 0.6 + 0.8 = 1.4.
  EXPECT_NEAR(cs::max_distance(cs::Plane{{0.6f, 0.8f, 0}, 0.0f}, cs::Aabb{{-1, -1, -1}, {1, 1, 1}}),
              1.4f, 1e-6f);
  cs::Camera c;
  c.pos = {1, 2, 3};
  c.yaw = 90.0f;  // looks toward -X
  c.fov = 60.0f;
  const cs::Frustum f = cs::Frustum::from_camera(c, 1.0f, 0.5f, 100.0f);
  EXPECT_FALSE(cs::outside(f, cs::Aabb{{-21, 1, 2}, {-19, 3, 4}}));   // ahead
  EXPECT_TRUE(cs::outside(f, cs::Aabb{{29, 1, 2}, {31, 3, 4}}));      // behind
  EXPECT_TRUE(cs::outside(f, cs::Aabb{{-21, 1, 39}, {-19, 3, 41}}));  // off to the side
  // A box around the eye crosses the near plane: kept. One plane per cylinder test agrees.
  EXPECT_FALSE(cs::outside(f, cs::Aabb{{0, 1, 2}, {2, 3, 4}}));
  const cs::Cylinder cyl{{-20, 2, 3}, 1, 2};
  EXPECT_EQ(cs::outside(f, cs::aabb_of(cyl)), cs::outside(f, cyl));
}

}  // namespace
