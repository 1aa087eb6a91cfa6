#include "scene/culling.hpp"

#include <algorithm>
#include <cmath>

namespace canopy::scene {

namespace {

// Plane through the camera position containing directions a and b, facing `inside`.
Plane side_plane(glm::vec3 pos, glm::vec3 a, glm::vec3 b, glm::vec3 inside) {
  glm::vec3 n = glm::normalize(glm::cross(a, b));
  if (glm::dot(n, inside) < 0.0f) n = -n;
  return {n, -glm::dot(n, pos)};
}

enum class Side { outside, inside, straddles };

// Sphere test with slack so float rounding never rejects a cluster whose members pass.
Side classify(const Frustum& f, const Sphere& s) {
  const float slack = 1e-4f * (1.0f + s.radius);
  Side side = Side::inside;
  for (const Plane& p : f.planes) {
    const float d = p.distance(s.centre);
    if (d < -s.radius - slack) return Side::outside;
    if (d < s.radius + slack) side = Side::straddles;
  }
  return side;
}

}  // namespace

Frustum Frustum::from_camera(const Camera& cam, float aspect, float near_plane, float far_plane) {
  const glm::vec3 f = cam.forward(), r = cam.right(), u = cam.up();
  const float tv = std::tan(0.5f * glm::radians(cam.fov));
  const float th = tv * aspect;
  Frustum fr;
  fr.planes[0] = {f, -glm::dot(f, cam.pos + f * near_plane)};
  fr.planes[1] = {-f, glm::dot(f, cam.pos + f * far_plane)};
  fr.planes[2] = side_plane(cam.pos, f - r * th, u, f);
  fr.planes[3] = side_plane(cam.pos, f + r * th, u, f);
  fr.planes[4] = side_plane(cam.pos, f - u * tv, r, f);
  fr.planes[5] = side_plane(cam.pos, f + u * tv, r, f);
  return fr;
}

float max_distance(const Plane& p, const Cylinder& c) {
  const float horizontal = std::sqrt(p.normal.x * p.normal.x + p.normal.z * p.normal.z);
  return p.distance(c.centre) + c.radius * horizontal + 0.5f * c.height * std::abs(p.normal.y);
}

bool outside(const Frustum& f, const Cylinder& c) {
  return std::any_of(f.planes.begin(), f.planes.end(),
                     [&](const Plane& p) { return max_distance(p, c) < 0.0f; });
}

float max_distance(const Plane& p, const Aabb& b) {
  const glm::vec3 h = b.half();
  return p.distance(b.centre()) + std::abs(p.normal.x) * h.x + std::abs(p.normal.y) * h.y +
         std::abs(p.normal.z) * h.z;
}

bool outside(const Frustum& f, const Aabb& b) {
  return std::any_of(f.planes.begin(), f.planes.end(),
                     [&](const Plane& p) { return max_distance(p, b) < 0.0f; });
}

std::vector<std::uint32_t> cull_brute_force(const Frustum& f,
                                            const std::vector<Cylinder>& cylinders) {
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < cylinders.size(); ++i)
    if (!outside(f, cylinders[i])) out.push_back(static_cast<std::uint32_t>(i));
  return out;
}

Culler::Culler(const std::vector<Cylinder>& cylinders, const Clustering& clustering)
    : cylinders_(cylinders), clustering_(clustering) {}

std::vector<std::uint32_t> Culler::visible(const Frustum& f) const {
  std::vector<std::uint32_t> out;
  visible(f, out);
  return out;
}

void Culler::visible(const Frustum& f, std::vector<std::uint32_t>& out) const {
  out.clear();
  for (const Cluster& cl : clustering_.clusters) {
    const Side side = classify(f, cl.sphere);
    if (side == Side::outside) continue;
    for (std::uint32_t m : cl.members)
      if (side == Side::inside || !outside(f, cylinders_[m])) out.push_back(m);
  }
  std::sort(out.begin(), out.end());
}

}  // namespace canopy::scene
