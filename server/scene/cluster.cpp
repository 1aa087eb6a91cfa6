#include "scene/cluster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "scene/rng.hpp"

namespace canopy::scene {

namespace {

float dist2(glm::vec3 a, glm::vec3 b) {
  const glm::vec3 d = a - b;
  return glm::dot(d, d);
}

std::vector<glm::vec3> kmeans_pp(const std::vector<glm::vec3>& pts, std::size_t k, Rng& rng) {
  std::vector<glm::vec3> centres{pts[rng.below(pts.size())]};
  std::vector<double> d2(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) d2[i] = static_cast<double>(dist2(pts[i], centres[0]));
  while (centres.size() < k) {
    double total = 0.0;
    for (double d : d2) total += d;
    std::size_t pick = rng.below(pts.size());
    if (total > 0.0) {
      double r = rng.uniform01() * total;
      for (pick = 0; pick + 1 < pts.size() && r >= d2[pick]; ++pick) r -= d2[pick];
    }
    centres.push_back(pts[pick]);
    for (std::size_t i = 0; i < pts.size(); ++i)
      d2[i] = std::min(d2[i], static_cast<double>(dist2(pts[i], pts[pick])));
  }
  return centres;
}

// Hamerly's exact acceleration of Lloyd's algorithm: per point an upper bound on the
// distance to its own centre and a lower bound on the distance to every other centre let
// most points skip the k-way search. Same fixed points as plain Lloyd.
class Hamerly {
 public:
  Hamerly(const std::vector<glm::vec3>& pts, std::vector<glm::vec3> centres)
      : pts_(pts),
        centres_(std::move(centres)),
        a_(pts.size(), 0),
        upper_(pts.size()),
        lower_(pts.size()) {
    for (std::size_t i = 0; i < pts_.size(); ++i) search(i);
  }

  // One Lloyd step (update means, then reassign); false when no assignment changed.
  bool step() {
    const std::vector<glm::vec3> old = centres_;
    update_means();
    std::vector<float> shift(centres_.size());
    for (std::size_t c = 0; c < centres_.size(); ++c) shift[c] = glm::length(centres_[c] - old[c]);
    std::size_t far1 = 0, far2 = 0;  // largest and second largest shift
    for (std::size_t c = 0; c < shift.size(); ++c) {
      if (shift[c] > shift[far1]) {
        far2 = far1;
        far1 = c;
      } else if (c != far1 && shift[c] > shift[far2]) {
        far2 = c;
      }
    }
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      upper_[i] += shift[a_[i]];
      lower_[i] -= a_[i] == far1 ? shift[far2] : shift[far1];
    }
    const std::vector<float> half = half_gaps();
    bool changed = false;
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      const float bound = std::max(half[a_[i]], lower_[i]);
      if (upper_[i] <= bound) continue;
      upper_[i] = std::sqrt(dist2(pts_[i], centres_[a_[i]]));
      if (upper_[i] <= bound) continue;
      const std::uint32_t before = a_[i];
      search(i);
      changed = changed || a_[i] != before;
    }
    return changed || reseeded_;
  }

  std::vector<std::uint32_t>& assignment() { return a_; }
  const std::vector<glm::vec3>& centres() const { return centres_; }

 private:
  void search(std::size_t i) {
    float d1 = std::numeric_limits<float>::max(), d2 = d1;
    std::uint32_t best = 0;
    for (std::size_t c = 0; c < centres_.size(); ++c) {
      const float d = dist2(pts_[i], centres_[c]);
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = static_cast<std::uint32_t>(c);
      } else if (d < d2) {
        d2 = d;
      }
    }
    a_[i] = best;
    upper_[i] = std::sqrt(d1);
    lower_[i] = centres_.size() > 1 ? std::sqrt(d2) : std::numeric_limits<float>::max();
  }

  // Half the distance from each centre to its nearest other centre.
  std::vector<float> half_gaps() const {
    std::vector<float> h(centres_.size(), std::numeric_limits<float>::max());
    for (std::size_t c = 0; c < centres_.size(); ++c)
      for (std::size_t o = c + 1; o < centres_.size(); ++o) {
        const float d = 0.5f * std::sqrt(dist2(centres_[c], centres_[o]));
        h[c] = std::min(h[c], d);
        h[o] = std::min(h[o], d);
      }
    return h;
  }

  // New means; an empty cluster takes the point farthest from its own centre.
  void update_means() {
    reseeded_ = false;
    std::vector<glm::dvec3> sum(centres_.size(), glm::dvec3(0.0));
    std::vector<std::size_t> n(centres_.size(), 0);
    for (std::size_t i = 0; i < pts_.size(); ++i) {
      sum[a_[i]] += glm::dvec3(pts_[i]);
      ++n[a_[i]];
    }
    for (std::size_t c = 0; c < centres_.size(); ++c)
      if (n[c] > 0) centres_[c] = glm::vec3(sum[c] / static_cast<double>(n[c]));
    for (std::size_t c = 0; c < centres_.size(); ++c) {
      if (n[c] > 0) continue;
      std::size_t far = 0;
      float far_d = -1.0f;
      for (std::size_t i = 0; i < pts_.size(); ++i) {
        const float d = n[a_[i]] > 1 ? dist2(pts_[i], centres_[a_[i]]) : -1.0f;
        if (d > far_d) {
          far_d = d;
          far = i;
        }
      }
      if (far_d < 0.0f) continue;
      --n[a_[far]];
      a_[far] = static_cast<std::uint32_t>(c);
      n[c] = 1;
      centres_[c] = pts_[far];
      upper_[far] = 0.0f;
      lower_[far] = 0.0f;  // forces a fresh search next step
      reseeded_ = true;
    }
  }

  const std::vector<glm::vec3>& pts_;
  std::vector<glm::vec3> centres_;
  std::vector<std::uint32_t> a_;
  std::vector<float> upper_, lower_;
  bool reseeded_ = false;
};

void compute_bounds(Cluster& cl, const std::vector<Cylinder>& cyl) {
  Aabb box = aabb_of(cyl[cl.members.front()]);
  for (std::uint32_t m : cl.members) {
    const Aabb b = aabb_of(cyl[m]);
    box.min = glm::min(box.min, b.min);
    box.max = glm::max(box.max, b.max);
  }
  cl.box = box;
  cl.sphere.centre = box.centre();
  float r = 0.0f;
  for (std::uint32_t m : cl.members) r = std::max(r, farthest_distance(cl.sphere.centre, cyl[m]));
  cl.sphere.radius = r * (1.0f + 1e-6f) + 1e-5f;  // float slack: containment must hold
}

}  // namespace

float farthest_distance(glm::vec3 p, const Cylinder& c) {
  const float horizontal = glm::length(glm::vec2(p.x - c.centre.x, p.z - c.centre.z)) + c.radius;
  const float vertical = std::abs(p.y - c.centre.y) + 0.5f * c.height;
  return std::sqrt(horizontal * horizontal + vertical * vertical);
}

Clustering cluster_instances(const std::vector<Cylinder>& cylinders, const ClusterConfig& config) {
  Clustering out;
  const std::size_t n = cylinders.size();
  if (n == 0) return out;
  std::size_t k = config.k > 0
                      ? config.k
                      : static_cast<std::size_t>(std::lround(std::sqrt(static_cast<double>(n))));
  k = std::clamp<std::size_t>(k, 1, n);
  const std::uint32_t max_it = config.max_iterations > 0 ? config.max_iterations : 30;

  std::vector<glm::vec3> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = cylinders[i].centre;
  Rng rng(mix_seed(config.seed, 0xC1u));
  Hamerly km(pts, kmeans_pp(pts, k, rng));
  for (out.iterations = 1; out.iterations <= max_it; ++out.iterations) {
    if (!km.step()) {
      out.converged = true;
      break;
    }
  }
  out.iterations = std::min(out.iterations, max_it);
  out.assignment = std::move(km.assignment());
  const std::vector<glm::vec3>& centres = km.centres();

  std::vector<Cluster> all(k);
  for (std::size_t i = 0; i < n; ++i)
    all[out.assignment[i]].members.push_back(static_cast<std::uint32_t>(i));
  std::vector<std::uint32_t> remap(k, 0);
  for (std::size_t c = 0; c < k; ++c) {
    if (all[c].members.empty()) continue;
    remap[c] = static_cast<std::uint32_t>(out.clusters.size());
    all[c].mean = centres[c];
    compute_bounds(all[c], cylinders);
    out.clusters.push_back(std::move(all[c]));
  }
  for (auto& a : out.assignment) a = remap[a];
  return out;
}

}  // namespace canopy::scene
