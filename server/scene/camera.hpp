// Camera: position, yaw, pitch (degrees) and vertical fov (degrees), world Y up.
// yaw 0 looks toward -Z, +90 toward -X (counter-clockwise seen from above); pitch + looks up,
// clamped to [-89.9, 89.9] by the basis functions; no roll. Matrices are glm/OpenGL
// conventions (right-handed view, clip depth -1..1). Plain value, any thread.
#pragma once

#include <glm/glm.hpp>

namespace canopy::scene {

inline constexpr float kMaxPitch = 89.9f;

struct Camera {
  glm::vec3 pos{0.0f};
  float yaw = 0.0f;
  float pitch = 0.0f;
  float fov = 60.0f;

  glm::vec3 forward() const;
  glm::vec3 right() const;  // horizontal
  glm::vec3 up() const;     // right x forward
  glm::mat4 view() const;
  glm::mat4 projection(float aspect, float near_plane, float far_plane) const;
};

// Yaw (degrees) that looks along the horizontal part of `dir`.
float yaw_toward(glm::vec3 dir);
// Pitch (degrees) that looks along `dir`.
float pitch_toward(glm::vec3 dir);
// Wrap to [0, 360).
float wrap_degrees(float deg);
// The camera turned so that what it sees at the image's centre moves `dx` pixels right and `dy`
// pixels down in a frame `height` pixels tall: a sub-pixel shift of the picture without
// parallax (canopy-bench's shifted reference), for shifts of a pixel or so: at a steep pitch a
// yaw also rolls the picture a little. Pitch stays within kMaxPitch.
Camera turned_by_pixels(const Camera& c, float dx, float dy, int height);

}  // namespace canopy::scene
