// Generator module: grows the skeleton (thesis 4.2, grow()/orient()), rules below.
#include "treegen/modules.hpp"

#include <algorithm>

namespace canopy::treegen {
namespace {

using detmath::Rng;
using detmath::Vec3;

constexpr Vec3 kUp{0, 1, 0};
constexpr uint64_t kRootId = 1;

float profile_factor(Profile p, float u) {
  switch (p) {
    case Profile::Flat: return 1.0f;
    case Profile::Conical: return 1.0f - 0.9f * u;  // long low branches, short at the top
    case Profile::Dome: return 0.35f + 0.65f * static_cast<float>(detmath::sin_poly(detmath::kPi * static_cast<double>(u)));
  }
  return 1.0f;
}

// Where a child attaches: point, radius, tangent and ring frame at fraction t of a part.
struct Attach {
  Vec3 p, t, u;
  float r;
};

Attach attach_at(const std::vector<SkelNode>& nodes, const WoodPart& part, float t) {
  float s = t * static_cast<float>(part.node_count - 1);
  uint32_t k = std::min(static_cast<uint32_t>(s), part.node_count - 2);
  float f = s - static_cast<float>(k);
  const SkelNode& a = nodes[part.first_node + k];
  const SkelNode& b = nodes[part.first_node + k + 1];
  Attach at;
  at.p = a.p + (b.p - a.p) * f;
  at.r = a.r + (b.r - a.r) * f;
  at.t = detmath::normalize(b.p - a.p, a.t);
  at.u = detmath::perpendicular(at.t, a.u);
  return at;
}

// orient(): direction of a child from its parent's frame; yaw about the parent axis, then pitch
// away from it.
Vec3 orient(const Attach& at, float yaw_deg, float pitch_deg, Vec3* radial) {
  float sy, cy, sp, cp;
  detmath::sincos_deg(yaw_deg, &sy, &cy);
  detmath::sincos_deg(pitch_deg, &sp, &cp);
  Vec3 v = detmath::cross(at.t, at.u);
  Vec3 r = at.u * cy + v * sy;
  *radial = r;
  return detmath::normalize(at.t * cp + r * sp, at.t);
}

class Grower {
 public:
  Grower(const SpeciesSpec& spec, uint64_t seed, Skeleton& out) : spec_(spec), seed_(seed), sk_(out) {}

  void grow_trunk() {
    const WoodType& w = spec_.wood[0];
    Rng rng = detmath::stream(seed_, kRootId);
    float len = w.length * (1.0f + w.length_jitter * rng.sym());
    Vec3 lean{0.02f * rng.sym(), 1.0f, 0.02f * rng.sym()};
    grow_part(0, -1, kRootId, rng, Vec3{0, 0, 0}, detmath::normalize(lean), Vec3{1, 0, 0}, len, w.radius);
  }

 private:
  int last_level() const { return std::clamp(spec_.levels, 1, kMaxWoodLevels) - 1; }

  int child_count(const WoodType& w, Rng& rng) const {
    int j = std::max(0, w.children_jitter);
    return std::clamp(w.children + rng.int_range(-j, j), 0, 10000);
  }

  void grow_part(int level, int parent, uint64_t id, Rng& rng, Vec3 base, Vec3 dir, Vec3 u_hint,
                 float len, float radius) {
    const WoodType& w = spec_.wood[static_cast<size_t>(level)];
    WoodPart part;
    part.level = level;
    part.parent = parent;
    part.id = id;
    part.first_node = static_cast<uint32_t>(sk_.nodes.size());
    part.node_count = static_cast<uint32_t>(std::max(2, w.nodes));
    lay_nodes(w, level, rng, part.node_count, base, dir, u_hint, len, radius);
    int index = static_cast<int>(sk_.parts.size());
    sk_.parts.push_back(part);
    int n = child_count(w, rng);
    if (level == last_level()) {
      grow_leaves(part, id, n);
    } else {
      for (int c = 0; c < n; ++c) grow_child(level + 1, index, c, n, len);
    }
  }

  // Nodes of one part: straight steps, bent after each by tropism, gravity and wobble.
  void lay_nodes(const WoodType& w, int level, Rng& rng, uint32_t count, Vec3 p, Vec3 d, Vec3 u_hint,
                 float len, float radius) {
    float seg = len / static_cast<float>(count - 1);
    uint32_t first = static_cast<uint32_t>(sk_.nodes.size());
    for (uint32_t i = 0; i < count; ++i) {
      float s = static_cast<float>(i) / static_cast<float>(count - 1);
      SkelNode node;
      node.p = p;
      node.r = radius * (1.0f - (1.0f - w.taper) * s);
      if (level > 0) node.p.y = std::max(node.p.y, node.r + 0.02f);  // keep wood above ground
      sk_.nodes.push_back(node);
      Vec3 wob{rng.sym(), rng.sym(), rng.sym()};
      p = node.p + d * seg;
      d = detmath::normalize(d + kUp * (w.up_tropism - w.gravity) + wob * w.wobble, d);
    }
    if (level == 0) sk_.nodes[first].p = Vec3{0, 0, 0};
    frame_nodes(first, count, u_hint, level == 0);
  }

  // Tangents by central differences, ring reference transported along the part (no twist).
  // The trunk's base ring is level (tangent +Y), so it lies on y = 0 around the pivot.
  void frame_nodes(uint32_t first, uint32_t count, Vec3 u_hint, bool level_base) {
    Vec3 u = u_hint;
    for (uint32_t i = 0; i < count; ++i) {
      const Vec3& prev = sk_.nodes[first + (i == 0 ? 0 : i - 1)].p;
      const Vec3& next = sk_.nodes[first + std::min(i + 1, count - 1)].p;
      SkelNode& n = sk_.nodes[first + i];
      n.t = (i == 0 && level_base) ? kUp : detmath::normalize(next - prev, kUp);
      u = detmath::perpendicular(n.t, u);
      n.u = u;
    }
  }

  void grow_child(int level, int parent_index, int c, int n, float parent_len) {
    const WoodType& w = spec_.wood[static_cast<size_t>(level)];
    const WoodType& pw = spec_.wood[static_cast<size_t>(level - 1)];
    const WoodPart parent = sk_.parts[static_cast<size_t>(parent_index)];
    uint64_t id = detmath::child_id(parent.id, static_cast<uint32_t>(c));
    Rng rng = detmath::stream(seed_, id);
    // Even spacing plus a minor random translation along the parent.
    float slot = (static_cast<float>(c) + 0.5f + 0.35f * rng.sym()) / static_cast<float>(n);
    float t = pw.child_t0 + (pw.child_t1 - pw.child_t0) * slot;
    Attach at = attach_at(sk_.nodes, parent, t);
    float yaw = w.yaw_step_deg * static_cast<float>(c) + w.yaw_jitter_deg * rng.sym();
    float pitch = w.pitch_deg + w.pitch_jitter_deg * rng.sym();
    Vec3 radial;
    Vec3 dir = orient(at, yaw, pitch, &radial);
    float len = parent_len * w.length * profile_factor(w.profile, slot) * (1.0f + w.length_jitter * rng.sym());
    float radius = std::min(at.r * w.radius, at.r);
    grow_part(level, parent_index, id, rng, at.p, dir, at.t, std::max(len, 0.05f), radius);
  }

  // Leaves on a twig; each faces the sun (up) as far as its direction allows.
  void grow_leaves(const WoodPart& twig, uint64_t twig_id, int n) {
    const LeafType& lt = spec_.leaf;
    sk_.leaf_groups.push_back(static_cast<uint32_t>(sk_.leaves.size()));
    for (int c = 0; c < n; ++c) {
      Rng rng = detmath::stream(seed_, detmath::child_id(twig_id, static_cast<uint32_t>(c)));
      float slot = (static_cast<float>(c) + 0.5f + 0.4f * rng.sym()) / static_cast<float>(n);
      Attach at = attach_at(sk_.nodes, twig, lt.t0 + (1.0f - lt.t0) * slot);
      Vec3 radial;
      // One draw per statement: the order of function arguments is unspecified in C++.
      float yaw = 360.0f * rng.uniform();
      float pitch = lt.pitch_deg + lt.pitch_jitter_deg * rng.sym();
      Vec3 dir = orient(at, yaw, pitch, &radial);
      Leaf leaf;
      leaf.base = at.p + radial * (at.r + lt.offset);
      leaf.base.y = std::max(leaf.base.y, 0.0f);
      leaf.dir = dir;
      leaf.side = detmath::perpendicular(dir, detmath::normalize(detmath::cross(dir, kUp), at.u));
      float size = 1.0f + lt.size_jitter * rng.sym();
      leaf.length = lt.length * size;
      leaf.width = lt.width * size;
      sk_.leaves.push_back(leaf);
    }
  }

  const SpeciesSpec& spec_;
  uint64_t seed_;
  Skeleton& sk_;
};

}  // namespace

Skeleton RuleGenerator::grow(const SpeciesSpec& spec, uint64_t seed) const {
  Skeleton sk;
  // Reserve for the largest tree the child counts allow (a few hundred kB at most).
  size_t parts = 0, nodes = 0, level_count = 1;
  for (int l = 0; l < std::clamp(spec.levels, 1, kMaxWoodLevels); ++l) {
    const WoodType& w = spec.wood[static_cast<size_t>(l)];
    parts += level_count;
    nodes += level_count * static_cast<size_t>(std::max(2, w.nodes));
    level_count *= static_cast<size_t>(std::max(0, w.children + std::max(0, w.children_jitter)));
  }
  sk.parts.reserve(parts);
  sk.nodes.reserve(nodes);
  sk.leaves.reserve(level_count);
  Grower(spec, seed, sk).grow_trunk();
  sk.leaf_groups.push_back(static_cast<uint32_t>(sk.leaves.size()));  // end sentinel
  return sk;
}

}  // namespace canopy::treegen
