#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "scene/layout.hpp"
#include "scene/scene.hpp"

namespace cs = canopy::scene;
using cs::ErrorCode;

namespace {

const std::vector<std::string> kPresets{"broadleaf", "conifer", "thesis-23k", "thesis-4k"};

cs::LoadResult load(const std::string& text) {
  return cs::load_scene_text(text, kPresets);
}

struct Case {
  const char* name;
  const char* text;
  ErrorCode code;
  const char* message_part;  // must appear in the message (path first)
};

const Case kCases[] = {
    {"unknown_key_species",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"cont":3}]})",
     ErrorCode::unknown_key, "species[0].cont: unknown key"},
    {"unknown_key_root", R"({"seed":1,"specie":[]})", ErrorCode::unknown_key,
     "specie: unknown key"},
    {"unknown_key_terrain",
     R"({"seed":1,"terrain":{"size":[10,10],"relief":1,"hills":2},"species":[]})",
     ErrorCode::unknown_key, "terrain.hills: unknown key"},
    {"missing_seed", R"({"species":[{"name":"a","preset":"conifer","seed":1,"count":3}]})",
     ErrorCode::missing_key, "seed: required key missing"},
    {"missing_count", R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1}]})",
     ErrorCode::missing_key, "species[0].count: required key missing"},
    {"missing_species", R"({"seed":1})", ErrorCode::missing_key, "species: required key missing"},
    {"wrong_type_count",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":"many"}]})",
     ErrorCode::wrong_type, "species[0].count: expected an integer"},
    {"wrong_type_fraction",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":2.5}]})",
     ErrorCode::wrong_type, "species[0].count: expected an integer"},
    {"wrong_type_root", R"([1,2])", ErrorCode::wrong_type, "(root): expected an object"},
    {"wrong_type_size", R"({"seed":1,"terrain":{"size":[10],"relief":1},"species":[]})",
     ErrorCode::wrong_type, "terrain.size: expected an array of 2 numbers"},
    {"wrong_type_draw", R"({"seed":1,"terrain":{"size":[10,10],"relief":1,"draw":1},"species":[]})",
     ErrorCode::wrong_type, "terrain.draw: expected a boolean"},
    {"wrong_type_shadows",
     R"({"seed":1,"terrain":{"size":[10,10],"relief":1,"draw":true,"shadows":"yes"},"species":[]})",
     ErrorCode::wrong_type, "terrain.shadows: expected a boolean"},
    {"shadows_without_draw",
     R"({"seed":1,"terrain":{"size":[10,10],"relief":1,"shadows":true},"species":[{"name":"a","preset":"conifer","seed":1,"count":3}]})",
     ErrorCode::needs_other_key, "terrain.shadows: needs \"draw\": true"},
    {"wrong_type_impostors",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":3}],"impostors":[]})",
     ErrorCode::wrong_type, "impostors: expected an object"},
    {"count_zero", R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":0}]})",
     ErrorCode::out_of_range, "species[0].count: out of range"},
    {"count_negative",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":-4}]})",
     ErrorCode::out_of_range, "species[0].count: out of range"},
    {"count_too_big",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":200001}]})",
     ErrorCode::out_of_range, "species[0].count: out of range"},
    {"scale_inverted",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":3,"scale":[2,1]}]})",
     ErrorCode::out_of_range, "species[0].scale: min must be <= max"},
    {"pitch_range",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":3}],"camera":{"spawn":{"pos":[0,0,0],"pitch":95}}})",
     ErrorCode::out_of_range, "camera.spawn.pitch: out of range"},
    {"total",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":150000},{"name":"b","preset":"conifer","seed":1,"count":50001}]})",
     ErrorCode::total_out_of_range, "species: total count 200001"},
    {"not_finite", R"({"seed":1,"terrain":{"size":[10,10],"relief":1e999},"species":[]})",
     ErrorCode::not_finite, "number overflow"},
    {"empty_species", R"({"seed":1,"species":[]})", ErrorCode::empty_species,
     "species: species list is empty"},
    {"duplicate",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":3},{"name":"a","preset":"broadleaf","seed":2,"count":3}]})",
     ErrorCode::duplicate_name, "species[1].name: duplicate species name 'a'"},
    {"unknown_preset", R"({"seed":1,"species":[{"name":"a","preset":"palm","seed":1,"count":3}]})",
     ErrorCode::unknown_preset, "species[0].preset: unknown preset 'palm'"},
    {"bad_json", "{\"seed\":1,\n  \"species\": [,]}", ErrorCode::bad_json,
     "bad JSON at line 2, column 15"},
    {"camera_path_missing_file",
     R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":3}],"camera":{"path":"/nonexistent/keys.json"}})",
     ErrorCode::io, "camera.path: '/nonexistent/keys.json'"},
};

class SceneErrors : public ::testing::TestWithParam<Case> {};

TEST_P(SceneErrors, NamedCodeAndPathInMessage) {
  const Case& c = GetParam();
  const cs::LoadResult r = load(c.text);
  ASSERT_FALSE(r) << c.name;
  EXPECT_EQ(r.error.code, c.code) << c.name << ": got " << cs::to_string(r.error.code) << " / "
                                  << r.error.message;
  EXPECT_NE(r.error.message.find(c.message_part), std::string::npos)
      << c.name << ": message was '" << r.error.message << "'";
}

INSTANTIATE_TEST_SUITE_P(All, SceneErrors, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           return std::string(i.param.name);
                         });

TEST(SceneFile, EveryErrorCodeOfTheSceneValidatorIsCovered) {
  std::vector<ErrorCode> seen;
  for (const Case& c : kCases) seen.push_back(c.code);
  for (ErrorCode code : {ErrorCode::io, ErrorCode::bad_json, ErrorCode::unknown_key,
                         ErrorCode::missing_key, ErrorCode::wrong_type, ErrorCode::out_of_range,
                         ErrorCode::not_finite, ErrorCode::empty_species, ErrorCode::duplicate_name,
                         ErrorCode::unknown_preset, ErrorCode::total_out_of_range,
                         ErrorCode::needs_other_key})
    EXPECT_NE(std::find(seen.begin(), seen.end(), code), seen.end()) << cs::to_string(code);
}

TEST(SceneFile, NonFiniteFromAJsonTreeIsRejected) {
  nlohmann::json doc = {{"seed", 1},
                        {"species",
                         {{{"name", "a"},
                           {"preset", "conifer"},
                           {"seed", 1},
                           {"count", 2},
                           {"detail", std::nan("")}}}}};
  const cs::LoadResult r = cs::load_scene_json(doc, kPresets);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error.code, ErrorCode::not_finite);
  EXPECT_EQ(r.error.path, "species[0].detail");
}

TEST(SceneFile, DefaultsAndValuesAreRead) {
  const cs::LoadResult r = load(R"({"seed":7,"terrain":{"size":[400,300],"relief":12},
    "species":[{"name":"oak","preset":"broadleaf","seed":3,"count":160},
               {"name":"fir","preset":"conifer","seed":4,"count":10,"detail":0.5,"lods":2,"scale":[1,1.5],"min_spacing":6}],
    "impostors":{"cache_mb":64},
    "camera":{"path":"orbit","spawn":{"pos":[1,2,3],"yaw":90,"pitch":-10,"fov":50}}})");
  ASSERT_TRUE(r) << r.error.message;
  const cs::SceneSpec& s = *r.scene;
  EXPECT_EQ(s.seed, 7u);
  ASSERT_TRUE(s.terrain);
  EXPECT_EQ(s.terrain->size, glm::vec2(400, 300));
  EXPECT_FLOAT_EQ(s.terrain->relief, 12.0f);
  EXPECT_EQ(s.terrain->seed, 7u);  // defaults to the scene seed
  EXPECT_FALSE(s.terrain->draw);
  EXPECT_FALSE(s.terrain->shadows);
  ASSERT_EQ(s.species.size(), 2u);
  EXPECT_EQ(s.species[0].name, "oak");
  EXPECT_FLOAT_EQ(s.species[0].detail, 1.0f);
  EXPECT_EQ(s.species[0].lods, 3u);
  EXPECT_EQ(s.species[0].scale, glm::vec2(0.8f, 1.2f));
  EXPECT_FALSE(s.species[0].min_spacing);
  EXPECT_FLOAT_EQ(s.species[1].detail, 0.5f);
  EXPECT_EQ(s.species[1].lods, 2u);
  EXPECT_EQ(s.species[1].scale, glm::vec2(1.0f, 1.5f));
  ASSERT_TRUE(s.species[1].min_spacing);
  EXPECT_FLOAT_EQ(*s.species[1].min_spacing, 6.0f);
  EXPECT_EQ(s.total_count(), 170u);
  EXPECT_EQ(s.impostors.at("cache_mb"), 64);
  EXPECT_EQ(s.camera.path.value_or(""), "orbit");
  ASSERT_TRUE(s.camera.spawn);
  EXPECT_EQ(s.camera.spawn->pos, glm::vec3(1, 2, 3));
  EXPECT_FLOAT_EQ(s.camera.spawn->fov, 50.0f);
}

TEST(SceneFile, KeyframeCameraPathIsResolvedAgainstTheSceneFolder) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("canopy-scene-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "keys.json")
      << R"({"keyframes":[{"t":0,"pos":[0,5,0],"yaw":0},{"t":4,"pos":[10,5,0],"yaw":90}]})";
  std::ofstream(dir / "bad-keys.json")
      << R"({"keyframes":[{"t":0,"pos":[0,5,0],"yaw":0},{"t":0,"pos":[1,5,0],"yaw":0}]})";
  std::ofstream(dir / "scene.json")
      << R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":3}],"camera":{"path":"keys.json"}})";
  std::ofstream(dir / "bad.json")
      << R"({"seed":1,"species":[{"name":"a","preset":"conifer","seed":1,"count":3}],"camera":{"path":"bad-keys.json"}})";
  const cs::LoadResult ok = cs::load_scene_file(dir / "scene.json", kPresets);
  ASSERT_TRUE(ok) << ok.error.message;
  EXPECT_EQ(std::filesystem::path(*ok.scene->camera.path), dir / "keys.json");
  const cs::LoadResult bad = cs::load_scene_file(dir / "bad.json", kPresets);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error.code, ErrorCode::not_increasing);
  EXPECT_NE(bad.error.message.find("keyframes[1].t"), std::string::npos) << bad.error.message;
  const cs::LoadResult missing = cs::load_scene_file(dir / "nope.json", kPresets);
  EXPECT_EQ(missing.error.code, ErrorCode::io);
  std::filesystem::remove_all(dir);
}

// Every shipped scene validates and lays out (with stand-in bounds for the presets).
TEST(SceneFile, EveryShippedSceneLoads) {
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(CANOPY_SCENES_DIR)) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    const cs::LoadResult r = cs::load_scene_file(entry.path(), kPresets);
    ASSERT_TRUE(r) << r.error.message;
    std::vector<cs::ModelBounds> bounds(r.scene->species.size(), cs::ModelBounds{4.5f, 14.0f});
    const cs::Layout layout = cs::build_layout(*r.scene, bounds);
    EXPECT_EQ(layout.placement.instances.size(), r.scene->total_count()) << entry.path();
    const cs::PathResult path = cs::make_path("", layout, r.scene->seed);
    EXPECT_TRUE(path) << entry.path() << ": " << path.error.message;
  }
  EXPECT_GE(files, 17u);  // 5 + 6 + 5 thesis scenes + default
}

TEST(SceneFile, ThesisSeriesHaveTheDeclaredCounts) {
  auto total = [](const std::string& name) {
    const cs::LoadResult r =
        cs::load_scene_file(std::string(CANOPY_SCENES_DIR) + "/" + name, kPresets);
    EXPECT_TRUE(r) << name << ": " << r.error.message;
    return r ? r.scene->total_count() : 0;
  };
  for (int n : {20, 40, 80, 160, 320})
    EXPECT_EQ(total("thesis-23k-" + std::to_string(n) + ".json"), std::uint64_t(n));
  for (int n : {80, 160, 320, 640, 1280, 2560})
    EXPECT_EQ(total("thesis-4k-" + std::to_string(n) + ".json"), std::uint64_t(n));
  for (int m : {1, 2, 4, 8, 16}) {
    const auto r = cs::load_scene_file(
        std::string(CANOPY_SCENES_DIR) + "/thesis-mix-" + std::to_string(m) + ".json", kPresets);
    ASSERT_TRUE(r) << r.error.message;
    EXPECT_EQ(r.scene->total_count(), 640u);
    EXPECT_EQ(r.scene->species.size(), std::size_t(m));
  }
}

}  // namespace
