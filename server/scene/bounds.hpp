// Small geometric value types shared by placement, clustering and culling.
// World: metres, right-handed, Y up. Plain values, any thread.
#pragma once

#include <glm/glm.hpp>

namespace canopy::scene {

// Axis-aligned rectangle on the ground plane (x, z).
struct Area {
  glm::vec2 min{0.0f};  // (x, z)
  glm::vec2 max{0.0f};
  glm::vec2 size() const { return max - min; }
  glm::vec2 centre() const { return 0.5f * (min + max); }
  bool contains(glm::vec2 xz) const {
    return xz.x >= min.x && xz.x <= max.x && xz.y >= min.y && xz.y <= max.y;
  }
};

// Upright (Y-axis) bounding cylinder of one instance.
struct Cylinder {
  glm::vec3 centre{0.0f};  // on the axis, half-way up
  float radius = 0.0f;
  float height = 0.0f;  // full height: spans centre.y +- height/2
};

struct Aabb {
  glm::vec3 min{0.0f};
  glm::vec3 max{0.0f};
  glm::vec3 centre() const { return 0.5f * (min + max); }
  glm::vec3 half() const { return 0.5f * (max - min); }
};

struct Sphere {
  glm::vec3 centre{0.0f};
  float radius = 0.0f;
};

inline Aabb aabb_of(const Cylinder& c) {
  const glm::vec3 h{c.radius, 0.5f * c.height, c.radius};
  return {c.centre - h, c.centre + h};
}

}  // namespace canopy::scene
