// libFuzzer: scene::load_scene_text with the tree generator's preset names. Inputs are bounded
// (4096 bytes) so one input cannot take seconds. A scene may name a keyframe file
// (camera.path); the harness never lets fuzz input pick a file to read (it could name
// /dev/zero): such documents are loaded with the path replaced by a missing relative file.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "scene/scene.hpp"
#include "treegen/treegen.hpp"

namespace {

constexpr std::size_t kMaxInput = 4096;

const std::vector<std::string>& presets() {
  static const std::vector<std::string> names = canopy::treegen::species_names();
  return names;
}

// True when the document names a camera path that is not a built-in one.
bool names_a_file(const nlohmann::json& doc) {
  if (!doc.is_object()) return false;
  const auto cam = doc.find("camera");
  if (cam == doc.end() || !cam->is_object()) return false;
  const auto path = cam->find("path");
  if (path == cam->end() || !path->is_string()) return false;
  const std::string s = path->get<std::string>();
  return s != "flythrough" && s != "orbit";
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > kMaxInput) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlohmann::json doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_discarded() && names_a_file(doc)) {
    doc["camera"]["path"] = "canopy-fuzz-missing-keyframes.json";
    const auto dir = std::filesystem::path("/nonexistent-canopy-fuzz");
    (void)canopy::scene::load_scene_json(doc, presets(), dir);
    return 0;
  }
  const canopy::scene::LoadResult r = canopy::scene::load_scene_text(text, presets());
  if (!r && r.error.code == canopy::scene::ErrorCode::none) __builtin_trap();  // failure names a code
  return 0;
}
