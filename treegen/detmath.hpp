// detmath: the only arithmetic treegen uses for anything that feeds the mesh bytes.
//
// Vec3 with + - * / and a correctly rounded sqrt (IEEE-754 exact on every machine), polynomial
// sin/cos (no libm transcendental), and a splitmix64 PRNG with one independent stream per
// component (stream(seed, component_id)). Never use std::sin/cos/pow/exp or <random>
// distributions in treegen: their results may differ between machines and libraries.
// Header-only, no state: safe from any thread.
#pragma once

#include <cmath>
#include <cstdint>

namespace canopy::treegen::detmath {

inline constexpr double kPi = 3.14159265358979323846;

// Reduces x to r in [-pi/2, pi/2] with sin(x) = sin(r), cos(x) = flip * cos(r). Exact integer
// arithmetic for the period count (no libm floor/fmod). Meant for |x| < 1e9.
inline double reduce(double x, double* flip) {
  const double two_pi = 2.0 * kPi;
  double t = x * (1.0 / two_pi) + 0.5;
  double k = static_cast<double>(static_cast<int64_t>(t));
  if (k > t) k -= 1.0;  // floor for negative t
  double r = x - k * two_pi;
  *flip = 1.0;
  if (r > kPi / 2) {
    r = kPi - r;
    *flip = -1.0;
  } else if (r < -kPi / 2) {
    r = -kPi - r;
    *flip = -1.0;
  }
  return r;
}
// Taylor polynomials on [-pi/2, pi/2]: truncation error < 1e-11. Pure + - * in double.
inline double sin_reduced(double r) {
  double r2 = r * r;
  double p = -1.0 / 1307674368000.0;
  p = p * r2 + 1.0 / 6227020800.0;
  p = p * r2 - 1.0 / 39916800.0;
  p = p * r2 + 1.0 / 362880.0;
  p = p * r2 - 1.0 / 5040.0;
  p = p * r2 + 1.0 / 120.0;
  p = p * r2 - 1.0 / 6.0;
  p = p * r2 + 1.0;
  return r * p;
}
inline double cos_reduced(double r) {
  double r2 = r * r;
  double p = 1.0 / 20922789888000.0;
  p = p * r2 - 1.0 / 87178291200.0;
  p = p * r2 + 1.0 / 479001600.0;
  p = p * r2 - 1.0 / 3628800.0;
  p = p * r2 + 1.0 / 40320.0;
  p = p * r2 - 1.0 / 720.0;
  p = p * r2 + 1.0 / 24.0;
  p = p * r2 - 1.0 / 2.0;
  return p * r2 + 1.0;
}
inline double sin_poly(double x) {
  double flip;
  return sin_reduced(reduce(x, &flip));
}
inline double cos_poly(double x) {
  double flip;
  double r = reduce(x, &flip);
  return flip * cos_reduced(r);
}
// Both at once (one reduction), for an angle in degrees.
inline void sincos_deg(float deg, float* s, float* c) {
  double flip;
  double r = reduce(static_cast<double>(deg) * (kPi / 180.0), &flip);
  *s = static_cast<float>(sin_reduced(r));
  *c = static_cast<float>(flip * cos_reduced(r));
}

struct Vec3 {
  float x = 0, y = 0, z = 0;
};
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline float length(Vec3 a) { return std::sqrt(dot(a, a)); }
// Unit vector along a; `fallback` when a is (nearly) zero.
inline Vec3 normalize(Vec3 a, Vec3 fallback = {0, 1, 0}) {
  float len = length(a);
  if (!(len > 1e-12f)) return fallback;
  return a * (1.0f / len);
}
// A unit vector perpendicular to unit t, as close to `hint` as possible.
inline Vec3 perpendicular(Vec3 t, Vec3 hint) {
  Vec3 u = hint - t * dot(hint, t);
  if (length(u) > 1e-4f) return normalize(u);
  Vec3 axis = (t.x * t.x < 0.5f) ? Vec3{1, 0, 0} : Vec3{0, 0, 1};
  return normalize(axis - t * dot(axis, t));
}

inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
// Id of the `index`-th child of component `parent` (ids are stable: they do not depend on how
// many random numbers any other component drew).
inline uint64_t child_id(uint64_t parent, uint32_t index) {
  return mix64(parent * 0x9E3779B97F4A7C15ull + index + 1);
}

// splitmix64: tiny, fast, full-period; integer only, so identical everywhere.
struct Rng {
  uint64_t state = 0;
  uint64_t next() {
    state += 0x9E3779B97F4A7C15ull;
    return mix64(state);
  }
  float uniform() { return static_cast<float>(next() >> 40) * (1.0f / 16777216.0f); }  // [0,1)
  float sym() { return uniform() * 2.0f - 1.0f; }                                        // [-1,1)
  float range(float lo, float hi) { return lo + (hi - lo) * uniform(); }
  // Integer in [lo, hi] (inclusive), lo <= hi.
  int int_range(int lo, int hi) {
    uint64_t n = static_cast<uint64_t>(hi - lo) + 1;
    return lo + static_cast<int>(((next() >> 32) * n) >> 32);
  }
};
inline Rng stream(uint64_t seed, uint64_t component_id) {
  return Rng{mix64(seed ^ mix64(component_id ^ 0xC0FFEE5EEDull))};
}

}  // namespace canopy::treegen::detmath
