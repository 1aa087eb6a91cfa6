#include "forest.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace canopy::engine {

std::vector<glm::vec3> support_points(std::span<const glm::vec3> points, int directions) {
  std::vector<glm::vec3> out;
  if (points.empty()) return out;
  std::vector<uint32_t> best(size_t(std::max(1, directions)), 0);
  std::vector<float> best_dot(best.size(), -1e30f);
  std::vector<glm::vec3> dirs(best.size());
  for (size_t k = 0; k < dirs.size(); ++k) {  // Fibonacci sphere: evenly spread directions
    const float y = 1.0f - 2.0f * (float(k) + 0.5f) / float(dirs.size());
    const float rr = std::sqrt(std::max(0.0f, 1.0f - y * y));
    const float phi = float(k) * 2.39996323f;
    dirs[k] = {rr * std::cos(phi), y, rr * std::sin(phi)};
  }
  for (uint32_t i = 0; i < points.size(); ++i) {
    for (size_t k = 0; k < dirs.size(); ++k) {
      const float d = glm::dot(points[i], dirs[k]);
      if (d > best_dot[k]) {
        best_dot[k] = d;
        best[k] = i;
      }
    }
  }
  std::sort(best.begin(), best.end());
  best.erase(std::unique(best.begin(), best.end()), best.end());
  for (uint32_t i : best) out.push_back(points[i]);
  return out;
}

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
    std::vector<glm::vec3> all;
    for (const treegen::Primitive* p : {&m.tree.lods[0].wood, &m.tree.lods[0].leaves})
      for (const treegen::Vertex& v : p->vertices)
        all.emplace_back(v.position[0], v.position[1], v.position[2]);
    m.hull = support_points(all);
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

void Forest::visible(const scene::Frustum& frustum, std::vector<uint32_t>& out) const {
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
