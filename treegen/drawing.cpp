// Drawing module: wood as tubes of rings, leaves as triangles; detail picks ring sides, node
// stride and leaf merging only (the skeleton, hence the silhouette, never changes).
#include "treegen/modules.hpp"

#include <algorithm>
#include <utility>

namespace canopy::treegen {
namespace {

using detmath::Vec3;

// Monotone in detail: k_max at detail 0 down to k_min at detail 1 (or the reverse).
int lerp_count(int at_zero, int at_one, double detail) {
  return at_zero + static_cast<int>((at_one - at_zero) * detail + (at_one >= at_zero ? 0.5 : -0.5));
}

void put(Primitive& prim, Vec3 p, Vec3 n) {
  Vertex v{{p.x, std::max(p.y, 0.0f), p.z}, {n.x, n.y, n.z}};
  prim.vertices.push_back(v);
}

struct RingTable {
  std::array<float, 64> c{}, s{};
  int sides = 0;
  void build(int n) {
    if (n == sides) return;
    sides = n;
    for (int j = 0; j < n; ++j) {
      double a = 2.0 * detmath::kPi * j / n;
      c[static_cast<size_t>(j)] = static_cast<float>(detmath::cos_poly(a));
      s[static_cast<size_t>(j)] = static_cast<float>(detmath::sin_poly(a));
    }
  }
};

void ring(Primitive& wood, const SkelNode& node, const RingTable& tab) {
  Vec3 v = detmath::cross(node.t, node.u);
  for (int j = 0; j < tab.sides; ++j) {
    Vec3 dir = node.u * tab.c[static_cast<size_t>(j)] + v * tab.s[static_cast<size_t>(j)];
    Vec3 n = detmath::normalize(dir, node.u);
    put(wood, node.p + n * node.r, n);
  }
}

// Quads between ring a (first vertex ia) and ring b (first vertex ib), outward-facing.
void join(Primitive& wood, uint32_t ia, uint32_t ib, int sides) {
  for (int j = 0; j < sides; ++j) {
    uint32_t j0 = static_cast<uint32_t>(j);
    uint32_t j1 = static_cast<uint32_t>((j + 1) % sides);
    for (uint32_t i : {ia + j0, ia + j1, ib + j1, ia + j0, ib + j1, ib + j0}) wood.indices.push_back(i);
  }
}

void draw_part(Primitive& wood, const Skeleton& sk, const WoodPart& part, int sides, int stride,
               RingTable& tab) {
  tab.build(sides);
  uint32_t last = part.node_count - 1;
  uint32_t prev_ring = 0;
  bool have_prev = false;
  for (uint32_t i = 0;; i = std::min(i + static_cast<uint32_t>(stride), last)) {
    uint32_t here = static_cast<uint32_t>(wood.vertices.size());
    ring(wood, sk.nodes[part.first_node + i], tab);
    if (have_prev) join(wood, prev_ring, here, sides);
    prev_ring = here;
    have_prev = true;
    if (i == last) break;
  }
}

Vec3 leaf_normal(Vec3 a, Vec3 b, Vec3 c, Vec3 fallback) {
  return detmath::normalize(detmath::cross(b - a, c - a), fallback);
}

// One triangle, wound so its normal points up (toward the sun).
void put_triangle(Primitive& leaves, Vec3 a, Vec3 b, Vec3 c, Vec3 fallback) {
  Vec3 n = leaf_normal(a, b, c, fallback);
  if (n.y < 0.0f) {
    std::swap(b, c);
    n = n * -1.0f;
  }
  uint32_t i = static_cast<uint32_t>(leaves.vertices.size());
  put(leaves, a, n);
  put(leaves, b, n);
  put(leaves, c, n);
  leaves.indices.push_back(i);
  leaves.indices.push_back(i + 1);
  leaves.indices.push_back(i + 2);
}

struct LeafCorners {
  Vec3 a, b, tip;
};
LeafCorners corners(const Leaf& l) {
  Vec3 half = l.side * (0.5f * l.width);
  return {l.base - half, l.base + half, l.base + l.dir * l.length};
}

// A run of leaves as one triangle through their tips: all of its corners are LOD0 vertices, so
// a merged LOD never leaves LOD0's bounding cylinder.
void draw_leaf_run(Primitive& leaves, const Leaf* run, int count) {
  LeafCorners first = corners(run[0]);
  Vec3 fallback = detmath::normalize(detmath::cross(run[0].side, run[0].dir));
  if (count == 1) {
    put_triangle(leaves, first.a, first.b, first.tip, fallback);
    return;
  }
  LeafCorners last = corners(run[count - 1]);
  Vec3 third = count >= 3 ? corners(run[count / 2]).tip : first.a;
  put_triangle(leaves, first.tip, third, last.tip, fallback);
}

}  // namespace

Mesh CylinderDrawer::draw(const Skeleton& sk, const SpeciesSpec& spec, double detail) const {
  const DrawStyle& st = spec.draw;
  std::vector<std::pair<int, int>> look(sk.parts.size());  // (sides, stride) per part
  size_t wood_vertices = 0, wood_indices = 0;
  for (size_t i = 0; i < sk.parts.size(); ++i) {
    size_t lv = static_cast<size_t>(std::clamp(sk.parts[i].level, 0, kMaxWoodLevels - 1));
    int sides = std::clamp(lerp_count(3, st.sides[lv], detail), 3, 64);
    int stride = std::max(1, lerp_count(st.max_stride[lv], 1, detail));
    look[i] = {sides, stride};
    size_t rings = (sk.parts[i].node_count - 2) / static_cast<uint32_t>(stride) + 2;
    wood_vertices += rings * static_cast<size_t>(sides);
    wood_indices += (rings - 1) * static_cast<size_t>(sides) * 6;
  }
  int merge = std::max(1, lerp_count(st.max_leaf_merge, 1, detail));
  Mesh mesh;
  mesh.wood.vertices.reserve(wood_vertices);
  mesh.wood.indices.reserve(wood_indices);
  mesh.leaves.vertices.reserve(sk.leaves.size() * 3);
  mesh.leaves.indices.reserve(sk.leaves.size() * 3);
  RingTable tab;
  for (size_t i = 0; i < sk.parts.size(); ++i)
    draw_part(mesh.wood, sk, sk.parts[i], look[i].first, look[i].second, tab);
  for (size_t g = 0; g + 1 < sk.leaf_groups.size(); ++g) {
    uint32_t begin = sk.leaf_groups[g], end = sk.leaf_groups[g + 1];
    for (uint32_t i = begin; i < end; i += static_cast<uint32_t>(merge)) {
      int count = static_cast<int>(std::min(end - i, static_cast<uint32_t>(merge)));
      draw_leaf_run(mesh.leaves, &sk.leaves[i], count);
    }
  }
  return mesh;
}

}  // namespace canopy::treegen
