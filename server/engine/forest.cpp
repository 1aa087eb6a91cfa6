#include "forest.hpp"

#include <algorithm>
#include <cstdio>

namespace canopy::engine {

std::unique_ptr<Forest> Forest::load(const std::string& scene_path, std::string& error) {
  auto r = scene::load_scene_file(scene_path, treegen::species_names());
  if (!r) {
    error = scene_path + ": " + r.error.message;
    return nullptr;
  }
  return from_spec(*r.scene, error);
}

std::unique_ptr<Forest> Forest::from_text(const std::string& scene_json, std::string& error) {
  auto r = scene::load_scene_text(scene_json, treegen::species_names());
  if (!r) {
    error = r.error.message;
    return nullptr;
  }
  return from_spec(*r.scene, error);
}

std::unique_ptr<Forest> Forest::from_spec(const scene::SceneSpec& spec, std::string& error) {
  std::unique_ptr<Forest> f(new Forest());
  std::vector<scene::ModelBounds> bounds;
  for (const scene::SpeciesSpec& s : spec.species) {
    Model m;
    m.species = s.name;
    const double detail = std::min(1.0, double(s.detail));
    const int lods = int(std::clamp<uint32_t>(s.lods, 1, uint32_t(treegen::kMaxLods)));
    const treegen::Error e = treegen::generate(s.preset, s.seed, detail, lods, m.tree);
    if (e != treegen::Error::None) {
      error = "species '" + s.name + "': " + treegen::error_message(e);
      return nullptr;
    }
    const double t0 = double(std::max<size_t>(1, m.tree.lods[0].triangles()));
    for (const treegen::Mesh& lod : m.tree.lods)
      m.lod_quality.push_back(float(std::max(1e-3, double(lod.triangles()) / t0)));
    bounds.push_back({m.tree.bounds.radius, m.tree.bounds.height});
    f->models_.push_back(std::move(m));
  }
  f->layout_ = scene::build_layout(spec, bounds);
  f->culler_ = std::make_unique<scene::Culler>(f->layout_.placement.cylinders, f->layout_.clusters);
  return f;
}

size_t Forest::triangles_per_model_mean() const {
  if (models_.empty()) return 0;
  size_t sum = 0;
  for (const Model& m : models_) sum += m.tree.lods[0].triangles();
  return sum / models_.size();
}

void Forest::visible(const scene::Camera& cam, float aspect, std::vector<uint32_t>& out) const {
  const auto frustum = scene::Frustum::from_camera(cam, aspect, kNearPlane, kFarPlane);
  culler_->visible(frustum, out);
}

float Forest::tint_of(uint32_t instance) {
  uint32_t h = instance * 2654435761u;
  h ^= h >> 16;
  h *= 0x45d9f3bu;
  h ^= h >> 16;
  return 0.85f + 0.30f * float(h & 0xffffu) / 65535.0f;
}

}  // namespace canopy::engine
