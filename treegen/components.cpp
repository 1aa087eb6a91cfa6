// Component module: the presets (component types and their proportions per species).
// Triangle counts at detail 1 (see README.md): broadleaf and conifer vary with the seed inside
// 4,000-25,000; thesis-23k and thesis-4k have fixed child counts, so every seed gives the same
// count (the thesis's 23,002 and 4,254 triangle models, within 2 %).
#include "treegen/modules.hpp"

namespace canopy::treegen {
namespace {

WoodType trunk(int nodes, float height, float radius, float taper, int children, int jitter, float t0) {
  WoodType w;
  w.kind = Kind::Trunk;
  w.nodes = nodes;
  w.length = height;
  w.length_jitter = 0.2f;
  w.radius = radius;
  w.taper = taper;
  w.children = children;
  w.children_jitter = jitter;
  w.child_t0 = t0;
  w.child_t1 = 0.97f;
  w.pitch_deg = 0.0f;
  w.pitch_jitter_deg = 0.0f;
  w.wobble = 0.015f;
  return w;
}

WoodType wood(Kind kind, int nodes, float length, float radius, int children, int jitter,
              float pitch, float yaw_step) {
  WoodType w;
  w.kind = kind;
  w.nodes = nodes;
  w.length = length;
  w.radius = radius;
  w.children = children;
  w.children_jitter = jitter;
  w.pitch_deg = pitch;
  w.yaw_step_deg = yaw_step;
  return w;
}

// Rounded crown: branches from 40 % of the trunk up, longest mid-crown, reaching upward.
SpeciesSpec make_broadleaf(const char* name, const char* summary, int branches, int subs, int twigs,
                           int leaves, int jitter, int trunk_sides) {
  SpeciesSpec s;
  s.name = name;
  s.summary = summary;
  s.levels = 4;
  s.wood[0] = trunk(10, 11.0f, 0.32f, 0.12f, branches, jitter, 0.4f);
  s.wood[1] = wood(Kind::Branch, 6, 0.48f, 0.55f, subs, jitter, 52.0f, 137.5f);
  s.wood[1].profile = Profile::Dome;
  s.wood[1].pitch_jitter_deg = 12.0f;
  s.wood[1].up_tropism = 0.06f;
  s.wood[1].wobble = 0.12f;
  s.wood[1].child_t0 = 0.25f;
  s.wood[2] = wood(Kind::Branch, 4, 0.5f, 0.6f, twigs, jitter, 45.0f, 137.5f);
  s.wood[2].up_tropism = 0.04f;
  s.wood[2].gravity = 0.02f;
  s.wood[2].wobble = 0.15f;
  s.wood[2].child_t0 = 0.2f;
  s.wood[3] = wood(Kind::Twig, 3, 0.45f, 0.6f, leaves, jitter > 0 ? 2 : 0, 40.0f, 180.0f);
  s.wood[3].wobble = 0.2f;
  s.leaf.length = 0.3f;
  s.leaf.width = 0.2f;
  s.leaf.t0 = 0.1f;
  s.draw.sides = {{trunk_sides, 7, 5, 3}};
  s.draw.max_stride = {{3, 2, 2, 1}};
  return s;
}

// Conical crown: whorl-like branches almost level, longest at the bottom, twigs in a flat
// spray, needle clumps as thin triangles.
SpeciesSpec make_conifer() {
  SpeciesSpec s;
  s.name = "conifer";
  s.summary = "spruce-like cone, 12-19 m";
  s.levels = 3;
  s.wood[0] = trunk(14, 15.5f, 0.3f, 0.05f, 42, 4, 0.12f);
  s.wood[0].child_t1 = 0.98f;
  s.wood[1] = wood(Kind::Branch, 5, 0.36f, 0.28f, 10, 1, 98.0f, 137.5f);
  s.wood[1].profile = Profile::Conical;
  s.wood[1].pitch_jitter_deg = 6.0f;
  s.wood[1].gravity = 0.04f;
  s.wood[1].wobble = 0.05f;
  s.wood[1].child_t0 = 0.15f;
  s.wood[2] = wood(Kind::Twig, 3, 0.4f, 0.5f, 18, 3, 55.0f, 180.0f);
  s.wood[2].profile = Profile::Conical;
  s.wood[2].yaw_jitter_deg = 25.0f;
  s.wood[2].wobble = 0.1f;
  s.leaf.length = 0.36f;
  s.leaf.width = 0.14f;
  s.leaf.t0 = 0.0f;
  s.leaf.pitch_deg = 60.0f;
  s.leaf.offset = 0.01f;
  s.draw.sides = {{10, 5, 3, 3}};
  s.draw.max_stride = {{4, 2, 1, 1}};
  return s;
}

// Fewer leaves, each larger, so a low-budget crown still reads as a crown from a distance.
SpeciesSpec bigger_leaves(SpeciesSpec s, float scale) {
  s.leaf.length *= scale;
  s.leaf.width *= scale;
  return s;
}

struct Table {
  SpeciesSpec broadleaf = make_broadleaf("broadleaf", "oak-like rounded crown, 9-17 m", 8, 5, 5, 34, 1, 12);
  SpeciesSpec conifer = make_conifer();
  SpeciesSpec thesis23k = make_broadleaf("thesis-23k", "the thesis's 23,002-triangle test model", 9, 6, 6, 51, 0, 19);
  SpeciesSpec thesis4k = bigger_leaves(
      make_broadleaf("thesis-4k", "the thesis's 4,254-triangle test model", 6, 4, 3, 28, 0, 13), 1.5f);
  std::vector<const SpeciesSpec*> list{&broadleaf, &conifer, &thesis23k, &thesis4k};
};

const Table& table() {
  static const Table t;
  return t;
}

}  // namespace

const std::vector<const SpeciesSpec*>& all_species() { return table().list; }

const SpeciesSpec* find_species(const std::string& name) {
  for (const SpeciesSpec* s : all_species())
    if (name == s->name) return s;
  return nullptr;
}

}  // namespace canopy::treegen
