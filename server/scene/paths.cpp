#include "scene/paths.hpp"

#include <algorithm>
#include <cmath>

#include "scene/json_check.hpp"
#include "scene/rng.hpp"
#include "scene/scene.hpp"
#include "scene/terrain.hpp"

namespace canopy::scene {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kLoopPoints = 9;
constexpr int kSamplesPerSegment = 512;

template <class T>
T or_default(T v, T fallback) {
  return v > T(0) ? v : fallback;
}

// Centripetal Catmull-Rom (Barry-Goldman) between p1 and p2, u in [0, 1].
glm::dvec2 catmull_rom(glm::dvec2 p0, glm::dvec2 p1, glm::dvec2 p2, glm::dvec2 p3, double u) {
  const double t1 = std::sqrt(std::max(glm::length(p1 - p0), 1e-6));
  const double t2 = t1 + std::sqrt(std::max(glm::length(p2 - p1), 1e-6));
  const double t3 = t2 + std::sqrt(std::max(glm::length(p3 - p2), 1e-6));
  const double t = t1 + (t2 - t1) * u;
  const glm::dvec2 a1 = ((t1 - t) * p0 + t * p1) / t1;
  const glm::dvec2 a2 = ((t2 - t) * p1 + (t - t1) * p2) / (t2 - t1);
  const glm::dvec2 a3 = ((t3 - t) * p2 + (t - t2) * p3) / (t3 - t2);
  const glm::dvec2 b1 = ((t2 - t) * a1 + t * a2) / t2;
  const glm::dvec2 b2 = ((t3 - t) * a2 + (t - t1) * a3) / (t3 - t1);
  return ((t2 - t) * b1 + (t - t1) * b2) / (t2 - t1);
}

std::vector<glm::dvec2> loop_points(const Area& area, double max_radius, Rng& rng) {
  const glm::dvec2 c(area.centre());
  const glm::dvec2 r = glm::min(0.375 * glm::dvec2(area.size()), glm::dvec2(max_radius));
  std::vector<glm::dvec2> pts;
  for (int i = 0; i < kLoopPoints; ++i) {
    const double a = 2.0 * kPi * (i + rng.uniform(-0.3, 0.3)) / kLoopPoints;
    const double rho = rng.uniform(0.5, 1.0);
    pts.push_back(c + rho * glm::dvec2(r.x * std::cos(a), r.y * std::sin(a)));
  }
  if (rng.below(2) == 1) std::reverse(pts.begin(), pts.end());
  return pts;
}

std::vector<glm::dvec2> sample_loop(const std::vector<glm::dvec2>& p) {
  const std::size_t n = p.size();
  std::vector<glm::dvec2> out;
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < kSamplesPerSegment; ++k)
      out.push_back(catmull_rom(p[(i + n - 1) % n], p[i], p[(i + 1) % n], p[(i + 2) % n],
                                static_cast<double>(k) / kSamplesPerSegment));
  return out;
}

// Resample a closed polyline at equal arc-length steps (so index ~ distance).
std::vector<glm::dvec2> resample_closed(const std::vector<glm::dvec2>& p) {
  const std::size_t n = p.size();
  std::vector<double> cum(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) cum[i + 1] = cum[i] + glm::length(p[(i + 1) % n] - p[i]);
  const std::size_t m =
      std::clamp<std::size_t>(static_cast<std::size_t>(cum[n] / 0.1), 2048, 65536);
  std::vector<glm::dvec2> out(m);
  std::size_t seg = 0;
  for (std::size_t k = 0; k < m; ++k) {
    const double s = cum[n] * static_cast<double>(k) / static_cast<double>(m);
    while (seg + 1 < n && cum[seg + 1] <= s) ++seg;
    const double len = cum[seg + 1] - cum[seg];
    const double u = len > 0.0 ? (s - cum[seg]) / len : 0.0;
    out[k] = glm::mix(p[seg], p[(seg + 1) % n], u);
  }
  return out;
}

// Circular moving average of v over +-w samples.
std::vector<double> smooth_circular(const std::vector<double>& v, std::size_t w) {
  const std::size_t n = v.size();
  std::vector<double> prefix(3 * n + 1, 0.0);
  for (std::size_t i = 0; i < 3 * n; ++i) prefix[i + 1] = prefix[i] + v[i % n];
  std::vector<double> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i + n - w, hi = i + n + w + 1;
    out[i] = (prefix[hi] - prefix[lo]) / static_cast<double>(2 * w + 1);
  }
  return out;
}

double smoothstep_integral(double u) {
  return u * u * u - 0.5 * u * u * u * u;
}

}  // namespace

// ---- Flythrough ----------------------------------------------------------------------

Flythrough::Flythrough(const Area& area, const Terrain* terrain, std::uint64_t seed,
                       const FlythroughConfig& config) {
  duration_ = or_default(config.duration, 60.0);
  fov_ = or_default(config.fov, 60.0f);
  const double cmin = static_cast<double>(or_default(config.min_clearance, 3.0f));
  const double cmax =
      std::max(cmin + 0.5, static_cast<double>(or_default(config.max_clearance, 8.0f)));
  Rng rng(mix_seed(seed, 0xF17u));

  const std::vector<glm::dvec2> xz = resample_closed(sample_loop(
      loop_points(area, static_cast<double>(or_default(config.max_radius, 150.0f)), rng)));
  const std::size_t n = xz.size();
  std::vector<double> ground(n);
  double xz_length = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    ground[i] = terrain ? static_cast<double>(terrain->height(static_cast<float>(xz[i].x),
                                                              static_cast<float>(xz[i].y)))
                        : 0.0;
    xz_length += glm::length(xz[(i + 1) % n] - xz[i]);
  }
  const std::size_t w = std::min<std::size_t>(
      n / 4, static_cast<std::size_t>(6.0 / (xz_length / static_cast<double>(n))));
  const std::vector<double> smooth = smooth_circular(ground, w);
  const double phase = rng.uniform(0.0, 2.0 * kPi);
  const double mid = 0.5 * (cmin + cmax), amp = 0.3 * (cmax - cmin), margin = 0.04 * (cmax - cmin);
  for (std::size_t i = 0; i <= n; ++i) {
    const std::size_t k = i % n;
    const double c =
        mid +
        amp * std::sin(2.0 * kPi * 3.0 * static_cast<double>(k) / static_cast<double>(n) + phase);
    const double y =
        std::clamp(smooth[k] + c, ground[k] + cmin + margin, ground[k] + cmax - margin);
    samples_.emplace_back(xz[k].x, y, xz[k].y);
    cumulative_.push_back(
        i == 0 ? 0.0 : cumulative_.back() + glm::length(glm::dvec3(samples_[i] - samples_[i - 1])));
  }

  const double lo = 1.25 * static_cast<double>(or_default(config.min_rate, 10.0f));
  const double hi = 0.92 * static_cast<double>(or_default(config.max_rate, 270.0f));
  auto level = [&] { return std::exp(rng.uniform(std::log(lo), std::log(hi))); };
  direction_ = rng.below(2) == 0 ? 1.0 : -1.0;
  double t = 0.0, yaw0 = rng.uniform(0.0, 360.0), l0 = level();
  while (t < duration_) {
    const double len = rng.uniform(1.5, 5.0), l1 = level();
    rates_.push_back({t, len, l0, l1, yaw0});
    yaw0 += direction_ * len * 0.5 * (l0 + l1);
    t += len;
    l0 = l1;
  }
  pitch_phase_[0] = rng.uniform(0.0, 2.0 * kPi);
  pitch_phase_[1] = rng.uniform(0.0, 2.0 * kPi);
}

glm::vec3 Flythrough::position(double s) const {
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), s);
  const std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - cumulative_.begin()),
                                                1, cumulative_.size() - 1) -
                        1;
  const double seg = cumulative_[i + 1] - cumulative_[i];
  const float u =
      seg > 0.0 ? static_cast<float>(std::clamp((s - cumulative_[i]) / seg, 0.0, 1.0)) : 0.0f;
  return glm::mix(samples_[i], samples_[i + 1], u);
}

float Flythrough::yaw(double t) const {
  const auto it = std::upper_bound(rates_.begin(), rates_.end(), t,
                                   [](double v, const RateSegment& r) { return v < r.start; });
  const RateSegment& r = *(it == rates_.begin() ? it : it - 1);
  const double u = std::clamp((t - r.start) / r.length, 0.0, 1.0);
  const double y = r.yaw0 + direction_ * r.length *
                                (r.level0 * u + (r.level1 - r.level0) * smoothstep_integral(u));
  return wrap_degrees(static_cast<float>(std::fmod(y, 360.0)));
}

float Flythrough::pitch(double t) const {
  return static_cast<float>(-4.0 + 6.0 * std::sin(2.0 * kPi * t / 13.0 + pitch_phase_[0]) +
                            3.0 * std::sin(2.0 * kPi * t / 5.3 + pitch_phase_[1]));
}

Camera Flythrough::at(double seconds) const {
  double t = seconds;  // [0, duration] as is (the 60 s run ends at t = 60); beyond wraps
  if (t < 0.0 || t > duration_) t = std::fmod(t, duration_);
  if (t < 0.0) t += duration_;
  Camera c;
  c.pos = position(length() * t / duration_);
  c.yaw = yaw(t);
  c.pitch = pitch(t);
  c.fov = fov_;
  return c;
}

// ---- Orbit ---------------------------------------------------------------------------

Orbit::Orbit(const OrbitConfig& config) : config_(config) {
  config_.radius = or_default(config.radius, 50.0f);
  config_.height = or_default(config.height, 20.0f);
  config_.period = or_default(config.period, 60.0);
  config_.fov = or_default(config.fov, 60.0f);
}

Camera Orbit::at(double seconds) const {
  const double a = 2.0 * kPi * seconds / config_.period;
  Camera c;
  c.pos =
      config_.centre + glm::vec3(config_.radius * static_cast<float>(std::sin(a)), config_.height,
                                 config_.radius * static_cast<float>(std::cos(a)));
  const glm::vec3 dir = config_.centre - c.pos;
  c.yaw = yaw_toward(dir);
  c.pitch = pitch_toward(dir);
  c.fov = config_.fov;
  return c;
}

// ---- Keyframes -----------------------------------------------------------------------

namespace {

bool read_keyframe(detail::Checker& c, const nlohmann::json& v, const std::string& p, Keyframe& k) {
  if (!c.object(v, p) || !c.known_keys(v, p, {"t", "pos", "yaw", "pitch", "fov"})) return false;
  const auto* t = c.member(v, p, "t", true);
  const auto* pos = c.member(v, p, "pos", true);
  const auto* yaw = c.member(v, p, "yaw", true);
  if (!t || !pos || !yaw) return false;
  if (!c.number(*t, detail::key_path(p, "t"), 0.0, 1.0e6, k.t)) return false;
  if (!c.numbers(*pos, detail::key_path(p, "pos"), 3, -1.0e6, 1.0e6, &k.pos.x)) return false;
  if (!c.number(*yaw, detail::key_path(p, "yaw"), -1.0e6, 1.0e6, k.yaw)) return false;
  if (const auto* pitch = c.member(v, p, "pitch", false))
    if (!c.number(*pitch, detail::key_path(p, "pitch"), -static_cast<double>(kMaxPitch),
                  static_cast<double>(kMaxPitch), k.pitch))
      return false;
  if (const auto* fov = c.member(v, p, "fov", false))
    if (!c.number(*fov, detail::key_path(p, "fov"), 1.0, 179.0, k.fov)) return false;
  return true;
}

double hermite(double v0, double m0, double v1, double m1, double h, double s) {
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * v0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * v1 +
         (s3 - s2) * h * m1;
}

}  // namespace

KeyframeResult load_keyframes_json(const nlohmann::json& doc) {
  detail::Checker c;
  KeyframeResult r;
  if (!c.object(doc, "") || !c.known_keys(doc, "", {"keyframes"})) return {{}, c.error()};
  const auto* keys = c.member(doc, "", "keyframes", true);
  if (!keys || !c.array(*keys, "keyframes")) return {{}, c.error()};
  if (keys->empty() || keys->size() > 100000) {
    c.fail(ErrorCode::out_of_range, "keyframes",
           "need 1 to 100000 keyframes, got " + std::to_string(keys->size()));
    return {{}, c.error()};
  }
  for (std::size_t i = 0; i < keys->size(); ++i) {
    Keyframe k;
    const std::string p = detail::index_path("keyframes", i);
    if (!read_keyframe(c, (*keys)[i], p, k)) return {{}, c.error()};
    if (!r.keyframes.empty() && k.t <= r.keyframes.back().t) {
      c.fail(ErrorCode::not_increasing, detail::key_path(p, "t"),
             "time must be greater than the previous keyframe's");
      return {{}, c.error()};
    }
    r.keyframes.push_back(k);
  }
  return r;
}

KeyframeResult load_keyframes_text(const std::string& text) {
  nlohmann::json doc;
  Error err;
  if (!detail::parse_json(text, doc, err)) return {{}, err};
  return load_keyframes_json(doc);
}

KeyframeResult load_keyframes_file(const std::filesystem::path& path) {
  std::string text;
  Error err;
  if (!read_text_file(path, text, err)) return {{}, err};
  return load_keyframes_text(text);
}

KeyframePath::KeyframePath(std::vector<Keyframe> keys) : keys_(std::move(keys)) {
  if (keys_.empty()) keys_.push_back({});
  for (std::size_t i = 1; i < keys_.size(); ++i) {
    float d = std::fmod(keys_[i].yaw - keys_[i - 1].yaw, 360.0f);
    if (d > 180.0f) d -= 360.0f;
    if (d <= -180.0f) d += 360.0f;
    keys_[i].yaw = keys_[i - 1].yaw + d;
  }
}

Camera KeyframePath::at(double seconds) const {
  const Keyframe& first = keys_.front();
  const Keyframe& last = keys_.back();
  if (keys_.size() == 1 || seconds <= first.t)
    return {first.pos, wrap_degrees(first.yaw), first.pitch, first.fov};
  if (seconds >= last.t) return {last.pos, wrap_degrees(last.yaw), last.pitch, last.fov};
  const auto it = std::upper_bound(keys_.begin(), keys_.end(), seconds,
                                   [](double v, const Keyframe& k) { return v < k.t; });
  const std::size_t i = static_cast<std::size_t>(it - keys_.begin()) - 1;
  const std::size_t n = keys_.size();
  const std::size_t a = i == 0 ? 0 : i - 1, b = std::min(i + 2, n - 1);
  const Keyframe &k0 = keys_[a], &k1 = keys_[i], &k2 = keys_[i + 1], &k3 = keys_[b];
  const double h = k2.t - k1.t, s = (seconds - k1.t) / h;
  const double d1 = k2.t - k0.t, d2 = k3.t - k1.t;
  auto interp = [&](float f0, float f1, float f2, float f3) {
    const double v0 = static_cast<double>(f0), v1 = static_cast<double>(f1),
                 v2 = static_cast<double>(f2), v3 = static_cast<double>(f3);
    return hermite(v1, (v2 - v0) / d1, v2, (v3 - v1) / d2, h, s);
  };
  Camera c;
  for (int axis = 0; axis < 3; ++axis)
    c.pos[axis] =
        static_cast<float>(interp(k0.pos[axis], k1.pos[axis], k2.pos[axis], k3.pos[axis]));
  c.yaw = wrap_degrees(static_cast<float>(interp(k0.yaw, k1.yaw, k2.yaw, k3.yaw)));
  c.pitch = std::clamp(static_cast<float>(interp(k0.pitch, k1.pitch, k2.pitch, k3.pitch)),
                       -kMaxPitch, kMaxPitch);
  c.fov = std::clamp(static_cast<float>(interp(k0.fov, k1.fov, k2.fov, k3.fov)), 1.0f, 179.0f);
  return c;
}

// ---- Factory -------------------------------------------------------------------------

PathResult make_path(const std::string& name_or_file, const Area& area, const Terrain* terrain,
                     std::uint64_t seed) {
  if (name_or_file == "flythrough") return {std::make_unique<Flythrough>(area, terrain, seed), {}};
  if (name_or_file == "orbit") {
    OrbitConfig o;
    const glm::vec2 c = area.centre();
    o.centre = {c.x, (terrain ? terrain->height(c.x, c.y) : 0.0f) + 4.0f, c.y};
    o.radius = 0.8f * 0.5f * std::max(area.size().x, area.size().y);
    o.height = std::max(10.0f, 0.25f * o.radius);
    return {std::make_unique<Orbit>(o), {}};
  }
  if (name_or_file.empty()) return {nullptr, {ErrorCode::bad_path, "", "empty camera path name"}};
  KeyframeResult k = load_keyframes_file(name_or_file);
  if (!k) return {nullptr, {k.error.code, k.error.path, name_or_file + ": " + k.error.message}};
  return {std::make_unique<KeyframePath>(std::move(k.keyframes)), {}};
}

}  // namespace canopy::scene
