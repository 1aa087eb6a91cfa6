// canopy::scene — the forest scene, pure CPU (no GL include). Main header of the module.
//
// PURPOSE
//   Everything about a scene that is not drawing: the scene file (JSON, DESIGN.md "Scene
//   file") and its validation, the seeded terrain heightfield (terrain.hpp), tree placement
//   with a minimum spacing (placement.hpp), k-means clusters (cluster.hpp), view-frustum
//   culling (culling.hpp), the camera (camera.hpp) and camera paths: the thesis fly-through,
//   an orbit and keyframe files (paths.hpp). layout.hpp ties them together.
//
// USAGE
//   auto r = canopy::scene::load_scene_file("server/scenes/default.json", {"broadleaf", ...});
//   if (!r) { log(r.error.message); return; }       // "species[0].cont: unknown key"
//   // build models with treegen from r.scene->species[i] (preset, seed, detail, lods),
//   // then bounds[i] = {radius, height} of each model:
//   auto layout = canopy::scene::build_layout(*r.scene, bounds);
//   auto path = canopy::scene::make_path("flythrough", layout, r.scene->seed);
//   Camera cam = path.path->at(seconds);
//
// SCENE FILE (every key other than these is an error)
//   seed        unsigned integer, required
//   terrain     optional {size:[x,z] m (0,100000], relief m [0,10000], seed (default: scene
//               seed), draw (bool, default false: the ground only sets tree elevation),
//               shadows (bool, default false; needs draw: the trees' shadows on the ground
//               under the fixed light from straight above, rendered once at start)}
//   species     required non-empty list of {name (unique), preset (one of the caller's
//               list), seed, count (1..200000), detail (default 1, (0,16]), lods (default 3,
//               1..16), scale [min,max] (default [0.8,1.2]), min_spacing m (optional)}
//               with total count <= 200000
//   impostors   optional object, kept raw for the engine to validate
//   camera      optional {path: "flythrough"|"orbit"|FILE (keyframe JSON, relative to the
//               scene file; validated here), spawn {pos:[x,y,z], yaw, pitch, fov}}
//   With no terrain the ground is flat (y = 0) and the trees stand in a square centred on
//   the origin sized from the counts and spacings (see placement.hpp, auto_area()).
//
// DOES NOT
//   build tree models (treegen does, the caller passes their bounds in), touch GL, or
//   validate the "impostors" object's contents (the engine does).
//
// THREADS
//   Functions are pure; results are plain values. Any thread, no shared state.
#pragma once

#include <cstdint>
#include <filesystem>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "scene/error.hpp"

namespace canopy::scene {

inline constexpr std::uint64_t kMaxCountPerSpecies = 200000;
inline constexpr std::uint64_t kMaxTotalCount = 200000;

struct TerrainSpec {
  glm::vec2 size{0.0f};  // metres along x and z, centred on the origin
  float relief = 0.0f;   // metres (peak-to-peak bound, see terrain.hpp)
  std::uint64_t seed = 0;
  bool draw = false;  // false: ground only sets tree elevation (thesis test drive)
  bool shadows = false;  // tree shadows on the drawn ground (needs draw)
};

struct SpeciesSpec {
  std::string name;
  std::string preset;  // tree-generator preset
  std::uint64_t seed = 0;
  std::uint32_t count = 0;
  float detail = 1.0f;
  std::uint32_t lods = 3;
  glm::vec2 scale{0.8f, 1.2f};       // [min, max]
  std::optional<float> min_spacing;  // metres; default derived from the model radius
};

struct SpawnSpec {
  glm::vec3 pos{0.0f};
  float yaw = 0.0f;
  float pitch = 0.0f;
  float fov = 60.0f;
};

struct CameraSpec {
  std::optional<std::string> path;  // "flythrough", "orbit" or a keyframe file (resolved)
  std::optional<SpawnSpec> spawn;
};

struct SceneSpec {
  std::uint64_t seed = 0;
  std::optional<TerrainSpec> terrain;
  std::vector<SpeciesSpec> species;
  nlohmann::json impostors;  // null when absent, else an object
  CameraSpec camera;
  std::uint64_t total_count() const;
};

struct LoadResult {
  std::optional<SceneSpec> scene;
  Error error;
  explicit operator bool() const { return scene.has_value(); }
};

// `presets`: the valid tree-generator preset names. Relative camera path files are
// resolved against the scene file's folder (load_scene_file) or `base_dir`. The first
// error found is returned; its message starts with the JSON path (callers add the file name).
// Duplicate keys inside one JSON object are not detected (the last one wins).
LoadResult load_scene_file(const std::filesystem::path& path,
                           const std::vector<std::string>& presets);
LoadResult load_scene_text(const std::string& text, const std::vector<std::string>& presets,
                           const std::filesystem::path& base_dir = {});
LoadResult load_scene_json(const nlohmann::json& doc, const std::vector<std::string>& presets,
                           const std::filesystem::path& base_dir = {});

// Reads a whole file; false on failure (err = io).
bool read_text_file(const std::filesystem::path& path, std::string& out, Error& err);

}  // namespace canopy::scene
