// View-frustum culling: six planes from a Camera, clusters tested first (sphere), then
// their members (upright cylinders); boxes (terrain tiles) by the same planes. Conservative: a tree
// is dropped only when its whole bounding cylinder lies behind one plane, so no visible tree is
// ever dropped; a cluster entirely inside every plane accepts its members untested. The result
// equals the brute-force per-cylinder test (cull_brute_force) exactly. THREADS: Culler is immutable
// after construction; visible() may be called from any number of threads.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "scene/bounds.hpp"
#include "scene/camera.hpp"
#include "scene/cluster.hpp"

namespace canopy::scene {

struct Plane {
  glm::vec3 normal{0.0f, 1.0f, 0.0f};  // unit, pointing inside
  float d = 0.0f;                      // inside: dot(normal, p) + d >= 0
  float distance(glm::vec3 p) const { return glm::dot(normal, p) + d; }
};

struct Frustum {
  std::array<Plane, 6> planes;  // near, far, left, right, bottom, top
  static Frustum from_camera(const Camera& cam, float aspect, float near_plane, float far_plane);
};

// Signed distance of the cylinder's farthest-inside point: < 0 means fully outside the plane.
float max_distance(const Plane& p, const Cylinder& c);
bool outside(const Frustum& f, const Cylinder& c);
// The same for an axis-aligned box (the corner farthest inside the plane): terrain tiles.
float max_distance(const Plane& p, const Aabb& b);
bool outside(const Frustum& f, const Aabb& b);

std::vector<std::uint32_t> cull_brute_force(const Frustum& f,
                                            const std::vector<Cylinder>& cylinders);

class Culler {
 public:
  // Keeps references: cylinders and clustering must outlive the Culler.
  Culler(const std::vector<Cylinder>& cylinders, const Clustering& clustering);
  // Visible instance indices, ascending.
  std::vector<std::uint32_t> visible(const Frustum& f) const;
  void visible(const Frustum& f, std::vector<std::uint32_t>& out) const;

 private:
  const std::vector<Cylinder>& cylinders_;
  const Clustering& clustering_;
};

}  // namespace canopy::scene
