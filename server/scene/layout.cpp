#include "scene/layout.hpp"

namespace canopy::scene {

Camera Layout::spawn() const {
  if (spec.camera.spawn) {
    const SpawnSpec& s = *spec.camera.spawn;
    return {s.pos, s.yaw, s.pitch, s.fov};
  }
  const glm::vec2 c = area.centre();
  const float z = area.max.y - 0.05f * area.size().y;
  return {glm::vec3(c.x, ground(c.x, z) + 6.0f, z), 0.0f, -5.0f, 60.0f};
}

Layout build_layout(const SceneSpec& spec, const std::vector<ModelBounds>& bounds,
                    const LayoutConfig& config) {
  Layout l;
  l.spec = spec;
  l.bounds = bounds;
  if (spec.terrain) {
    l.terrain.emplace(*spec.terrain, config.terrain);
    l.area = l.terrain->area();
  } else {
    l.area = auto_area(spec.species, bounds, config.placement);
  }
  GroundFn ground;
  if (l.terrain) ground = [t = &*l.terrain](float x, float z) { return t->height(x, z); };
  l.placement = place_trees(spec.species, bounds, l.area, ground, spec.seed, config.placement);
  l.clusters = cluster_instances(l.placement.cylinders, {config.clusters, 0, spec.seed});
  return l;
}

PathResult make_path(const std::string& name_or_file, const Layout& layout, std::uint64_t seed) {
  std::string name = name_or_file;
  if (name.empty()) name = layout.spec.camera.path.value_or("flythrough");
  return make_path(name, layout.area, layout.terrain_ptr(), seed);
}

}  // namespace canopy::scene
