#include "scene/camera.hpp"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace canopy::scene {

glm::vec3 Camera::forward() const {
  const float y = glm::radians(yaw);
  const float p = glm::radians(std::clamp(pitch, -kMaxPitch, kMaxPitch));
  return {-std::sin(y) * std::cos(p), std::sin(p), -std::cos(y) * std::cos(p)};
}

glm::vec3 Camera::right() const {
  const float y = glm::radians(yaw);
  return {std::cos(y), 0.0f, -std::sin(y)};
}

glm::vec3 Camera::up() const {
  return glm::cross(right(), forward());
}

glm::mat4 Camera::view() const {
  return glm::lookAt(pos, pos + forward(), up());
}

glm::mat4 Camera::projection(float aspect, float near_plane, float far_plane) const {
  return glm::perspective(glm::radians(fov), aspect, near_plane, far_plane);
}

float yaw_toward(glm::vec3 dir) {
  return wrap_degrees(glm::degrees(std::atan2(-dir.x, -dir.z)));
}

float pitch_toward(glm::vec3 dir) {
  const float h = glm::length(glm::vec2(dir.x, dir.z));
  return std::clamp(glm::degrees(std::atan2(dir.y, h)), -kMaxPitch, kMaxPitch);
}

float wrap_degrees(float deg) {
  float w = std::fmod(deg, 360.0f);
  if (w < 0.0f) w += 360.0f;
  return w >= 360.0f ? 0.0f : w;
}

Camera turned_by_pixels(const Camera& c, float dx, float dy, int height) {
  Camera t = c;
  if (height <= 0) return t;
  // A pixel's angle at the centre; turning left (yaw up) moves the picture right, looking up
  // (pitch up) moves it down. A turn in yaw sweeps the centre by the yaw times cos(pitch).
  const double pixel = std::atan(2.0 * std::tan(glm::radians(double(c.fov)) * 0.5) / height);
  const double p = glm::radians(double(std::clamp(c.pitch, -kMaxPitch, kMaxPitch)));
  t.yaw = wrap_degrees(c.yaw + float(glm::degrees(double(dx) * pixel / std::cos(p))));
  t.pitch = std::clamp(c.pitch + float(glm::degrees(double(dy) * pixel)), -kMaxPitch, kMaxPitch);
  return t;
}

}  // namespace canopy::scene
