// impostor/importance.hpp — how much an object matters this frame, eq 5.1-5.5.
//
// tau(o) = (wp*g(o,view) + ws*g(o,secview) + wr*rnd01) / (wp+ws+wr), in [0,1], where
// g(o,view) = (ks*alpha + kf*(dn/d) + kc*(FOV-2*theta)/FOV) / (ks+kf+kc) for an object in view
// and 0 otherwise. Each factor has its own function so each equation is tested on its own.
// Does NOT: cull, or decide anything (the planner compares tau with the critical threshold).
// Thread-safety: pure functions; random01 is a stateless hash (same inputs, same value).
#pragma once

#include <cstdint>

#include "impostor/config.hpp"
#include "impostor/geometry.hpp"

namespace canopy::impostor {

// alpha of eq 5.2 (apparent size): h*w*cr / (4 d^2 tan^2(FOV/2)) while w < d tan(FOV/2) and
// h < (d/cr) tan(FOV/2); 1 once either bound is reached. FOV = horizontal FOV.
float apparent_size(float w, float h, float d, float tan_half_hfov, float cr);

// theta of eq 5.2: angle between vf and u projected onto the plane orthogonal to vu (radians,
// acos clamped). u pointing straight along vu (no horizontal part) gives 0.
float horizontal_angle(glm::vec3 vf, glm::vec3 vu, glm::vec3 u);

// Whether the bounding sphere (centre, c) touches the view frustum (no far plane).
bool in_view(const CameraFrame& cam, glm::vec3 centre, float c);

// g(o, view) of eq 5.2/5.3, in [0,1].
float view_importance(const Config& cfg, const CameraFrame& cam, const Cylinder& cyl);

// The dead-reckoned secondary view of eq 5.4-5.5: psi = now - prev (translation and rotation),
// secondary = now + k*psi. The rotation is extrapolated as k times the rotation taking prev's
// orientation to now's (angle capped at 180 degrees). Zero motion returns `now`.
Camera secondary_view(const Camera& prev, const Camera& now, float k);

// Deterministic uniform value in [0,1) from (seed, frame, object): a splitmix64 hash, so the
// random term does not depend on the order objects are visited in.
float random01(std::uint64_t seed, std::uint64_t frame, std::uint32_t object);

// tau of eq 5.1, in [0,1], from the two g values and the random draw.
float importance(const Config& cfg, float g_primary, float g_secondary, float rnd01);

}  // namespace canopy::impostor
