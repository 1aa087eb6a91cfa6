// K-means clustering of instances (GREMM section 9 / thesis 5.7): clusters speed up
// view-frustum culling and are the unit for cluster impostors later.
// k-means++ initialisation from our own seeded PRNG, then Lloyd iterations (at most
// max_iterations, stop early when no assignment changes), accelerated exactly with
// Hamerly's distance bounds. Points are the cylinders' centres. An emptied cluster is
// re-seeded with the point farthest from its centre.
// Every instance ends in exactly one cluster; bounds contain the members' whole cylinders.
// Cost O(n * k) for the seeding, then mostly O(n + k^2) per iteration. THREADS: pure function.
#pragma once

#include <cstdint>
#include <vector>

#include "scene/bounds.hpp"

namespace canopy::scene {

struct ClusterConfig {
  std::uint32_t k = 0;               // 0: round(sqrt(n)), clamped to [1, n]
  std::uint32_t max_iterations = 0;  // 0: 30
  std::uint64_t seed = 0;
};

struct Cluster {
  glm::vec3 mean{0.0f};                // k-means centre
  std::vector<std::uint32_t> members;  // instance indices, ascending
  Aabb box;                            // of the members' cylinders
  Sphere sphere;                       // around box centre, containing every member cylinder
};

struct Clustering {
  std::vector<Cluster> clusters;          // none empty
  std::vector<std::uint32_t> assignment;  // instance -> cluster
  std::uint32_t iterations = 0;
  bool converged = false;
};

Clustering cluster_instances(const std::vector<Cylinder>& cylinders,
                             const ClusterConfig& config = {});

// Farthest distance from p to any point of the cylinder.
float farthest_distance(glm::vec3 p, const Cylinder& c);

}  // namespace canopy::scene
