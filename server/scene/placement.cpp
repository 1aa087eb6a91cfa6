#include "scene/placement.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "scene/rng.hpp"

namespace canopy::scene {

namespace {

constexpr double kTwoPi = 6.283185307179586;

struct Point {
  glm::vec2 xz;
  float spacing;
};

// Uniform grid over the area; cells are at least as wide as the widest pair distance, so
// every conflict lies in the 3x3 neighbourhood. Indices in a cell are in insertion order.
class Grid {
 public:
  Grid(const Area& area, float min_cell) : area_(area) {
    const glm::vec2 size = glm::max(area.size(), glm::vec2(1e-3f));
    const float cap_cell = std::sqrt(size.x * size.y / 4.0e6f);  // at most ~4M cells
    cell_ = std::max({min_cell, cap_cell, 1e-3f});
    nx_ = std::max(1, static_cast<int>(std::ceil(size.x / cell_)));
    nz_ = std::max(1, static_cast<int>(std::ceil(size.y / cell_)));
    cells_.resize(static_cast<std::size_t>(nx_) * static_cast<std::size_t>(nz_));
  }

  bool is_free(glm::vec2 p, float s) const {
    const auto [ci, cj] = cell_of(p);
    for (int j = std::max(cj - 1, 0); j <= std::min(cj + 1, nz_ - 1); ++j)
      for (int i = std::max(ci - 1, 0); i <= std::min(ci + 1, nx_ - 1); ++i)
        for (std::uint32_t k : cells_[index(i, j)]) {
          const float d = 0.5f * (s + points_[k].spacing);
          const glm::vec2 e = points_[k].xz - p;
          if (glm::dot(e, e) < d * d) return false;
        }
    return true;
  }

  void add(glm::vec2 p, float s) {
    const auto [ci, cj] = cell_of(p);
    cells_[index(ci, cj)].push_back(static_cast<std::uint32_t>(points_.size()));
    points_.push_back({p, s});
  }

  // Remove every point with index >= mark (they sit at the tail of their cells).
  void truncate(std::size_t mark) {
    for (std::size_t k = mark; k < points_.size(); ++k) {
      const auto [ci, cj] = cell_of(points_[k].xz);
      auto& c = cells_[index(ci, cj)];
      while (!c.empty() && c.back() >= mark) c.pop_back();
    }
    points_.resize(mark);
  }

  std::size_t size() const { return points_.size(); }
  const Point& point(std::size_t k) const { return points_[k]; }

 private:
  std::pair<int, int> cell_of(glm::vec2 p) const {
    const int i = static_cast<int>((p.x - area_.min.x) / cell_);
    const int j = static_cast<int>((p.y - area_.min.y) / cell_);
    return {std::clamp(i, 0, nx_ - 1), std::clamp(j, 0, nz_ - 1)};
  }
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(j) * nx_ + i; }

  Area area_;
  float cell_ = 1.0f;
  int nx_ = 1;
  int nz_ = 1;
  std::vector<std::vector<std::uint32_t>> cells_;
  std::vector<Point> points_;
};

glm::vec2 random_point(Rng& rng, const Area& a) {
  return {static_cast<float>(rng.uniform(static_cast<double>(a.min.x), static_cast<double>(a.max.x))),
          static_cast<float>(rng.uniform(static_cast<double>(a.min.y), static_cast<double>(a.max.y)))};
}

// Dart throwing: uniform candidates until `count` new points or the dart budget is spent.
void throw_darts(Grid& g, Rng& rng, const Area& a, float s, std::size_t mark, std::size_t count,
                 int per_tree) {
  const std::size_t budget = static_cast<std::size_t>(per_tree) * count + 1000;
  for (std::size_t d = 0; d < budget && g.size() - mark < count; ++d) {
    const glm::vec2 p = random_point(rng, a);
    if (g.is_free(p, s)) g.add(p, s);
  }
}

bool try_annulus(Grid& g, Rng& rng, const Area& a, glm::vec2 centre, float s, int candidates) {
  for (int c = 0; c < candidates; ++c) {
    const double r = std::sqrt(rng.uniform(1.0, 4.0)) * static_cast<double>(s);
    const double t = rng.uniform(0.0, kTwoPi);
    const glm::vec2 p = centre + glm::vec2(static_cast<float>(r * std::cos(t)),
                                           static_cast<float>(r * std::sin(t)));
    if (a.contains(p) && g.is_free(p, s)) {
      g.add(p, s);
      return true;
    }
  }
  return false;
}

// Bridson: grow from every point of this species (>= mark) to a maximal set; restart from
// fresh darts while any still land.
void bridson_fill(Grid& g, Rng& rng, const Area& a, float s, std::size_t mark, int candidates) {
  std::vector<std::size_t> active;
  for (std::size_t k = mark; k < g.size(); ++k) active.push_back(k);
  int failed_darts = 0;
  while (failed_darts < 200) {
    if (active.empty()) {
      const glm::vec2 p = random_point(rng, a);
      if (!g.is_free(p, s)) {
        ++failed_darts;
        continue;
      }
      g.add(p, s);
      active.push_back(g.size() - 1);
    }
    const std::size_t pick = rng.below(active.size());
    if (try_annulus(g, rng, a, g.point(active[pick]).xz, s, candidates)) {
      active.push_back(g.size() - 1);
    } else {
      active[pick] = active.back();
      active.pop_back();
    }
  }
}

// Keep a seeded random subset of exactly `count` of the points >= mark.
void keep_subset(Grid& g, Rng& rng, std::size_t mark, std::size_t count) {
  std::vector<glm::vec2> pts;
  for (std::size_t k = mark; k < g.size(); ++k) pts.push_back(g.point(k).xz);
  const float s = g.point(mark).spacing;
  for (std::size_t i = 0; i < count; ++i) std::swap(pts[i], pts[i + rng.below(pts.size() - i)]);
  g.truncate(mark);
  for (std::size_t i = 0; i < count; ++i) g.add(pts[i], s);
}

SpeciesPlacement place_species(Grid& g, Rng& rng, const Area& a, float spacing, std::size_t count,
                               int candidates, int darts) {
  SpeciesPlacement r{spacing, spacing, false, false};
  const std::size_t mark = g.size();
  for (;;) {
    throw_darts(g, rng, a, r.spacing, mark, count, darts);
    if (g.size() - mark < count) {
      r.bridson = true;
      bridson_fill(g, rng, a, r.spacing, mark, candidates);
    }
    if (g.size() - mark >= count) break;
    g.truncate(mark);
    r.spacing *= 0.9f;
    r.shrunk = true;
  }
  if (g.size() - mark > count) keep_subset(g, rng, mark, count);
  return r;
}

Instance make_instance(std::uint32_t model, glm::vec2 xz, const SpeciesSpec& s, Rng& rng,
                       const GroundFn& ground) {
  Instance in;
  in.model = model;
  in.position = {xz.x, ground ? ground(xz.x, xz.y) : 0.0f, xz.y};
  in.yaw_deg = static_cast<float>(rng.uniform(0.0, 360.0));
  if (in.yaw_deg >= 360.0f) in.yaw_deg = 0.0f;
  in.scale = static_cast<float>(rng.uniform(static_cast<double>(s.scale.x), static_cast<double>(s.scale.y)));
  in.scale = std::clamp(in.scale, s.scale.x, s.scale.y);
  return in;
}

// Demand sum(n * s^2) above ~0.55 of the area cannot be met (random packings jam near
// 0.65-0.7 / s^2): shrink every spacing up front instead of failing attempt after attempt.
float presize_factor(const std::vector<SpeciesSpec>& species, const std::vector<float>& spacing,
                     const Area& a) {
  double demand = 0.0;
  for (std::size_t k = 0; k < species.size(); ++k)
    demand += static_cast<double>(species[k].count) * static_cast<double>(spacing[k]) *
              static_cast<double>(spacing[k]);
  const double supply = 0.55 * static_cast<double>(a.size().x) * static_cast<double>(a.size().y);
  return demand > supply ? static_cast<float>(std::sqrt(supply / demand)) : 1.0f;
}

}  // namespace

bool Placement::shrunk() const {
  return std::any_of(species.begin(), species.end(),
                     [](const SpeciesPlacement& s) { return s.shrunk; });
}

float species_spacing(const SpeciesSpec& s, const ModelBounds& b, const PlacementConfig& c) {
  if (s.min_spacing) return *s.min_spacing;
  const float factor = c.spacing_factor > 0.0f ? c.spacing_factor : 1.0f;
  const float spacing = factor * b.radius * 0.5f * (s.scale.x + s.scale.y);
  return spacing > 0.01f ? spacing : 1.0f;
}

Area auto_area(const std::vector<SpeciesSpec>& species, const std::vector<ModelBounds>& bounds,
               const PlacementConfig& c) {
  double sum = 0.0;
  for (std::size_t k = 0; k < species.size() && k < bounds.size(); ++k) {
    const double s = static_cast<double>(species_spacing(species[k], bounds[k], c));
    sum += static_cast<double>(species[k].count) * s * s;
  }
  const float half = 0.5f * std::max(10.0f, static_cast<float>(std::sqrt(2.0 * sum)));
  return {glm::vec2(-half), glm::vec2(half)};
}

Cylinder cylinder_of(const Instance& i, const ModelBounds& b) {
  const float h = b.height * i.scale;
  return {i.position + glm::vec3(0.0f, 0.5f * h, 0.0f), b.radius * i.scale, h};
}

Placement place_trees(const std::vector<SpeciesSpec>& species,
                      const std::vector<ModelBounds>& bounds, const Area& area,
                      const GroundFn& ground, std::uint64_t seed, const PlacementConfig& c) {
  Placement out;
  if (species.size() != bounds.size() || species.empty()) return out;
  const int candidates = c.candidates > 0 ? c.candidates : 30;
  const int darts = c.darts_per_tree > 0 ? c.darts_per_tree : 30;
  std::vector<float> spacing(species.size());
  for (std::size_t k = 0; k < species.size(); ++k)
    spacing[k] = species_spacing(species[k], bounds[k], c);
  const float pre = presize_factor(species, spacing, area);
  std::vector<std::size_t> order(species.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return spacing[a] > spacing[b]; });

  Grid grid(area, *std::max_element(spacing.begin(), spacing.end()) * pre);
  out.species.resize(species.size());
  std::vector<std::size_t> first(species.size());
  for (std::size_t k : order) {
    Rng rng(mix_seed(mix_seed(seed, species[k].seed), k));
    first[k] = grid.size();
    out.species[k] =
        place_species(grid, rng, area, spacing[k] * pre, species[k].count, candidates, darts);
    out.species[k].requested_spacing = spacing[k];
    out.species[k].shrunk = out.species[k].shrunk || pre < 1.0f;
  }
  for (std::size_t k = 0; k < species.size(); ++k) {
    Rng attr(mix_seed(mix_seed(seed, species[k].seed), k + 0x5CA1Eull));
    for (std::size_t n = 0; n < species[k].count; ++n) {
      const Instance in = make_instance(static_cast<std::uint32_t>(k), grid.point(first[k] + n).xz,
                                        species[k], attr, ground);
      out.instances.push_back(in);
      out.cylinders.push_back(cylinder_of(in, bounds[k]));
    }
  }
  return out;
}

}  // namespace canopy::scene
