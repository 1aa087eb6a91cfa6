#include "scene/layout.hpp"

#include <gtest/gtest.h>

#include "scene/culling.hpp"

namespace cs = canopy::scene;

namespace {

const std::vector<std::string> kPresets{"broadleaf", "conifer"};

cs::SceneSpec parse(const std::string& text) {
  const cs::LoadResult r = cs::load_scene_text(text, kPresets);
  EXPECT_TRUE(r) << r.error.message;
  return r ? *r.scene : cs::SceneSpec{};
}

TEST(Layout, NoTerrainMeansFlatGroundInAnAutoSizedSquare) {
  const cs::SceneSpec s =
      parse(R"({"seed":3,"species":[{"name":"a","preset":"conifer","seed":1,"count":200}]})");
  const cs::Layout l = cs::build_layout(s, {{4.0f, 12.0f}});
  EXPECT_FALSE(l.terrain);
  ASSERT_EQ(l.placement.instances.size(), 200u);
  const float side = std::sqrt(2.0f * 200.0f * 16.0f);  // documented in placement.hpp
  EXPECT_NEAR(l.area.size().x, side, 1e-3f);
  EXPECT_NEAR(l.area.size().y, side, 1e-3f);
  EXPECT_NEAR(l.area.centre().x, 0.0f, 1e-5f);
  for (const auto& in : l.placement.instances) {
    EXPECT_EQ(in.position.y, 0.0f);
    EXPECT_TRUE(l.area.contains({in.position.x, in.position.z}));
  }
  EXPECT_EQ(l.clusters.assignment.size(), 200u);
  const cs::Camera spawn = l.spawn();
  EXPECT_NEAR(spawn.pos.y, 6.0f, 1e-5f);
  EXPECT_TRUE(l.area.contains({spawn.pos.x, spawn.pos.z}));
}

TEST(Layout, TerrainSetsAreaAndTreeElevationAndSceneCameraIsUsed) {
  const cs::SceneSpec s = parse(R"({"seed":3,"terrain":{"size":[120,80],"relief":10,"draw":true},
    "species":[{"name":"a","preset":"conifer","seed":1,"count":60},{"name":"b","preset":"broadleaf","seed":2,"count":40}],
    "camera":{"path":"orbit","spawn":{"pos":[1,20,3],"yaw":45,"pitch":-10,"fov":70}}})");
  const cs::Layout l = cs::build_layout(s, {{3.0f, 10.0f}, {5.0f, 16.0f}});
  ASSERT_TRUE(l.terrain);
  EXPECT_TRUE(l.terrain->spec().draw);
  EXPECT_EQ(l.area.size(), glm::vec2(120, 80));
  ASSERT_EQ(l.placement.instances.size(), 100u);
  for (const auto& in : l.placement.instances)
    EXPECT_FLOAT_EQ(in.position.y, l.terrain->height(in.position.x, in.position.z));
  EXPECT_EQ(l.spawn().pos, glm::vec3(1, 20, 3));
  EXPECT_FLOAT_EQ(l.spawn().fov, 70.0f);
  const cs::PathResult p = cs::make_path("", l, 1);
  ASSERT_TRUE(p);
  EXPECT_NE(dynamic_cast<const cs::Orbit*>(p.path.get()), nullptr);
  // Culling over the built layout keeps every tree in front of an overview camera.
  const cs::Culler culler(l.placement.cylinders, l.clusters);
  cs::Camera top;
  top.pos = {0, 300, 0};
  top.pitch = -89.9f;
  top.fov = 60.0f;
  EXPECT_EQ(culler.visible(cs::Frustum::from_camera(top, 1.5f, 1.0f, 1000.0f)).size(), 100u);
}

TEST(Layout, SameSpecSameLayout) {
  const cs::SceneSpec s = parse(R"({"seed":9,"terrain":{"size":[100,100],"relief":8},
    "species":[{"name":"a","preset":"conifer","seed":1,"count":120}]})");
  const cs::Layout a = cs::build_layout(s, {{4.0f, 12.0f}}),
                   b = cs::build_layout(s, {{4.0f, 12.0f}});
  ASSERT_EQ(a.placement.instances.size(), b.placement.instances.size());
  for (std::size_t i = 0; i < a.placement.instances.size(); ++i)
    EXPECT_EQ(a.placement.instances[i].position, b.placement.instances[i].position);
  EXPECT_EQ(a.clusters.assignment, b.clusters.assignment);
}

}  // namespace
