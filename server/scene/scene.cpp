#include "scene/scene.hpp"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "scene/json_check.hpp"
#include "scene/paths.hpp"

namespace canopy::scene {

using detail::Checker;
using detail::index_path;
using detail::key_path;
using nlohmann::json;

std::uint64_t SceneSpec::total_count() const {
  std::uint64_t n = 0;
  for (const auto& s : species) n += s.count;
  return n;
}

namespace {

constexpr double kMaxCoord = 1.0e6;

bool read_terrain(Checker& c, const json& v, std::uint64_t scene_seed, TerrainSpec& t) {
  const std::string p = "terrain";
  if (!c.object(v, p) || !c.known_keys(v, p, {"size", "relief", "seed", "draw", "shadows"}))
    return false;
  const json* size = c.member(v, p, "size", true);
  const json* relief = c.member(v, p, "relief", true);
  if (!size || !relief) return false;
  if (!c.numbers(*size, key_path(p, "size"), 2, 1.0, 100000.0, &t.size.x)) return false;
  if (!c.number(*relief, key_path(p, "relief"), 0.0, 10000.0, t.relief)) return false;
  t.seed = scene_seed;
  if (const json* s = c.member(v, p, "seed", false))
    if (!c.integer(*s, key_path(p, "seed"), 0, UINT64_MAX, t.seed)) return false;
  if (const json* d = c.member(v, p, "draw", false))
    if (!c.boolean(*d, key_path(p, "draw"), t.draw)) return false;
  if (const json* s = c.member(v, p, "shadows", false)) {
    if (!c.boolean(*s, key_path(p, "shadows"), t.shadows)) return false;
    if (t.shadows && !t.draw)
      return c.fail(ErrorCode::needs_other_key, key_path(p, "shadows"),
                    "needs \"draw\": true (shadows fall on the drawn ground)");
  }
  return true;
}

bool read_species_optionals(Checker& c, const json& v, const std::string& p, SpeciesSpec& s) {
  std::uint64_t u = 0;
  if (const json* d = c.member(v, p, "detail", false)) {
    if (!c.number(*d, key_path(p, "detail"), 0.0, 16.0, s.detail)) return false;
    if (s.detail <= 0.0f)
      return c.fail(ErrorCode::out_of_range, key_path(p, "detail"), "must be > 0");
  }
  if (const json* l = c.member(v, p, "lods", false)) {
    if (!c.integer(*l, key_path(p, "lods"), 1, 16, u)) return false;
    s.lods = static_cast<std::uint32_t>(u);
  }
  if (const json* sc = c.member(v, p, "scale", false)) {
    if (!c.numbers(*sc, key_path(p, "scale"), 2, 0.01, 100.0, &s.scale.x)) return false;
    if (s.scale.x > s.scale.y)
      return c.fail(ErrorCode::out_of_range, key_path(p, "scale"), "min must be <= max");
  }
  if (const json* m = c.member(v, p, "min_spacing", false)) {
    float f = 0.0f;
    if (!c.number(*m, key_path(p, "min_spacing"), 0.01, 1000.0, f)) return false;
    s.min_spacing = f;
  }
  return true;
}

bool read_species(Checker& c, const json& v, const std::string& p,
                  const std::vector<std::string>& presets, SpeciesSpec& s) {
  if (!c.object(v, p) ||
      !c.known_keys(v, p,
                    {"name", "preset", "seed", "count", "detail", "lods", "scale", "min_spacing"}))
    return false;
  const json* name = c.member(v, p, "name", true);
  const json* preset = c.member(v, p, "preset", true);
  const json* seed = c.member(v, p, "seed", true);
  const json* count = c.member(v, p, "count", true);
  if (!name || !preset || !seed || !count) return false;
  if (!c.string(*name, key_path(p, "name"), s.name)) return false;
  if (!c.string(*preset, key_path(p, "preset"), s.preset)) return false;
  if (std::find(presets.begin(), presets.end(), s.preset) == presets.end())
    return c.fail(ErrorCode::unknown_preset, key_path(p, "preset"),
                  "unknown preset '" + s.preset + "'");
  if (!c.integer(*seed, key_path(p, "seed"), 0, UINT64_MAX, s.seed)) return false;
  std::uint64_t n = 0;
  if (!c.integer(*count, key_path(p, "count"), 1, kMaxCountPerSpecies, n)) return false;
  s.count = static_cast<std::uint32_t>(n);
  return read_species_optionals(c, v, p, s);
}

bool read_species_list(Checker& c, const json& v, const std::vector<std::string>& presets,
                       std::vector<SpeciesSpec>& out) {
  const std::string p = "species";
  if (!c.array(v, p)) return false;
  if (v.empty()) return c.fail(ErrorCode::empty_species, p, "species list is empty");
  std::set<std::string> names;
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    SpeciesSpec s;
    if (!read_species(c, v[i], index_path(p, i), presets, s)) return false;
    if (!names.insert(s.name).second)
      return c.fail(ErrorCode::duplicate_name, key_path(index_path(p, i), "name"),
                    "duplicate species name '" + s.name + "'");
    total += s.count;
    out.push_back(std::move(s));
  }
  if (total > kMaxTotalCount)
    return c.fail(
        ErrorCode::total_out_of_range, p,
        "total count " + std::to_string(total) + " exceeds " + std::to_string(kMaxTotalCount));
  return true;
}

bool read_spawn(Checker& c, const json& v, SpawnSpec& s) {
  const std::string p = "camera.spawn";
  if (!c.object(v, p) || !c.known_keys(v, p, {"pos", "yaw", "pitch", "fov"})) return false;
  const json* pos = c.member(v, p, "pos", true);
  if (!pos || !c.numbers(*pos, key_path(p, "pos"), 3, -kMaxCoord, kMaxCoord, &s.pos.x))
    return false;
  if (const json* y = c.member(v, p, "yaw", false))
    if (!c.number(*y, key_path(p, "yaw"), -kMaxCoord, kMaxCoord, s.yaw)) return false;
  if (const json* y = c.member(v, p, "pitch", false))
    if (!c.number(*y, key_path(p, "pitch"), -89.9, 89.9, s.pitch)) return false;
  if (const json* y = c.member(v, p, "fov", false))
    if (!c.number(*y, key_path(p, "fov"), 1.0, 179.0, s.fov)) return false;
  return true;
}

bool read_camera_path(Checker& c, const json& v, const std::filesystem::path& base_dir,
                      std::string& out) {
  const std::string p = "camera.path";
  if (!c.string(v, p, out)) return false;
  if (out == "flythrough" || out == "orbit") return true;
  std::filesystem::path file(out);
  if (file.is_relative() && !base_dir.empty()) file = base_dir / file;
  const KeyframeResult k = load_keyframes_file(file);
  if (!k) return c.fail(k.error.code, p, "'" + file.string() + "': " + k.error.message);
  out = file.string();
  return true;
}

bool read_camera(Checker& c, const json& v, const std::filesystem::path& base_dir,
                 CameraSpec& cam) {
  const std::string p = "camera";
  if (!c.object(v, p) || !c.known_keys(v, p, {"path", "spawn"})) return false;
  if (const json* path = c.member(v, p, "path", false)) {
    std::string s;
    if (!read_camera_path(c, *path, base_dir, s)) return false;
    cam.path = s;
  }
  if (const json* spawn = c.member(v, p, "spawn", false)) {
    SpawnSpec s;
    if (!read_spawn(c, *spawn, s)) return false;
    cam.spawn = s;
  }
  return true;
}

bool read_scene(Checker& c, const json& doc, const std::vector<std::string>& presets,
                const std::filesystem::path& base_dir, SceneSpec& s) {
  if (!c.object(doc, "") ||
      !c.known_keys(doc, "", {"seed", "terrain", "species", "impostors", "camera"}))
    return false;
  const json* seed = c.member(doc, "", "seed", true);
  if (!seed || !c.integer(*seed, "seed", 0, UINT64_MAX, s.seed)) return false;
  if (const json* t = c.member(doc, "", "terrain", false)) {
    TerrainSpec ts;
    if (!read_terrain(c, *t, s.seed, ts)) return false;
    s.terrain = ts;
  }
  const json* species = c.member(doc, "", "species", true);
  if (!species || !read_species_list(c, *species, presets, s.species)) return false;
  if (const json* imp = c.member(doc, "", "impostors", false)) {
    if (!c.object(*imp, "impostors")) return false;
    s.impostors = *imp;
  }
  if (const json* cam = c.member(doc, "", "camera", false))
    if (!read_camera(c, *cam, base_dir, s.camera)) return false;
  return true;
}

}  // namespace

bool read_text_file(const std::filesystem::path& path, std::string& out, Error& err) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    err = {ErrorCode::io, "", "cannot open '" + path.string() + "'"};
    return false;
  }
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) {
    err = {ErrorCode::io, "", "cannot read '" + path.string() + "'"};
    return false;
  }
  out = s.str();
  return true;
}

LoadResult load_scene_json(const json& doc, const std::vector<std::string>& presets,
                           const std::filesystem::path& base_dir) {
  Checker c;
  SceneSpec s;
  if (!read_scene(c, doc, presets, base_dir, s)) return {std::nullopt, c.error()};
  return {std::move(s), {}};
}

LoadResult load_scene_text(const std::string& text, const std::vector<std::string>& presets,
                           const std::filesystem::path& base_dir) {
  json doc;
  Error err;
  if (!detail::parse_json(text, doc, err)) return {std::nullopt, err};
  return load_scene_json(doc, presets, base_dir);
}

LoadResult load_scene_file(const std::filesystem::path& path,
                           const std::vector<std::string>& presets) {
  std::string text;
  Error err;
  if (!read_text_file(path, text, err)) return {std::nullopt, err};
  return load_scene_text(text, presets, path.parent_path());
}

}  // namespace canopy::scene
