// impostor/geometry.hpp — camera and bounding-cylinder maths shared by the policy.
//
// Usage: describe the viewer with Camera (world space, metres, Y up), turn it into a sanitised
// orthonormal CameraFrame with make_frame() once per frame, then ask the helpers below.
// Every function returns finite values for any finite input (degenerate vectors fall back to
// documented defaults; FOV is clamped to [0.01, 179.9] degrees; distances are floored at 1e-9).
// Does NOT: cull (the caller hands in the visible objects), or know about GL conventions.
// Thread-safety: pure functions.
#pragma once

#include <glm/vec3.hpp>

namespace canopy::impostor {

struct Camera {
  glm::vec3 position{0.0f};
  glm::vec3 forward{0.0f, 0.0f, -1.0f};  // need not be normalised
  glm::vec3 up{0.0f, 1.0f, 0.0f};        // need not be orthogonal to forward
  float vfov_deg = 60.0f;                // VERTICAL field of view
  float aspect = 0.0f;                   // width/height; 0 = width_px/height_px
  float near_m = 0.1f;                   // near-plane distance dn
  int width_px = 800;
  int height_px = 600;
};

// Sanitised, orthonormal view of a Camera.
struct CameraFrame {
  glm::vec3 position{0.0f};
  glm::vec3 vf{0.0f, 0.0f, -1.0f};  // forward
  glm::vec3 vu{0.0f, 1.0f, 0.0f};   // up, orthogonal to vf
  glm::vec3 vr{1.0f, 0.0f, 0.0f};   // right
  float hfov = 1.0f;                // horizontal FOV, radians (the FOV of eq 5.2)
  float vfov = 1.0f;                // vertical FOV, radians
  float tan_half_h = 0.5f;
  float tan_half_v = 0.5f;
  float side_norm_h = 1.0f;  // sqrt(1 + tan_half_h^2): normalises the side-plane test
  float side_norm_v = 1.0f;
  float cr = 1.0f;  // screen x/y ratio
  float near_m = 0.1f;
  float width_px = 800.0f;
};

CameraFrame make_frame(const Camera& c);

// Upright bounding cylinder of an object in world space. centre = the middle of the axis.
struct Cylinder {
  glm::vec3 centre{0.0f};
  float radius = 0.0f;  // w/2
  float height = 0.0f;  // h
};

// c of GREMM.md §1: the largest distance from the cylinder centre to a point inside it.
float bounding_c(const Cylinder& cyl);

// True when `p` lies inside or on the cylinder (the camera-inside rule for critical objects).
bool inside_cylinder(const Cylinder& cyl, glm::vec3 p);

// acos with its argument clamped to [-1, 1] (a NaN argument gives pi/2).
float safe_acos(float x);

// v normalised, or `fallback` when |v| is tiny or not finite.
glm::vec3 safe_normalize(glm::vec3 v, glm::vec3 fallback);

// A world-space direction expressed in the frame of a model placed with yaw `yaw_deg`
// (rotation about +Y, counter-clockwise seen from above): the inverse rotation.
glm::vec3 world_to_model(glm::vec3 world_dir, float yaw_deg);
glm::vec3 model_to_world(glm::vec3 model_dir, float yaw_deg);

// Angle between two unit vectors in radians, clamped (dot slightly above 1 gives 0).
float angle_between(glm::vec3 a, glm::vec3 b);

}  // namespace canopy::impostor
