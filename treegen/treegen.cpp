#include "treegen/treegen.hpp"

#include "treegen/modules.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace canopy::treegen {
namespace {

struct Fnv {
  uint64_t h = 0xcbf29ce484222325ull;
  void word(uint32_t w) {
    for (int b = 0; b < 4; ++b) {
      h ^= (w >> (8 * b)) & 0xffu;
      h *= 0x100000001b3ull;
    }
  }
  void f(float x) {
    uint32_t w;
    std::memcpy(&w, &x, 4);
    word(w);
  }
  void prim(const Primitive& p) {
    for (const Vertex& v : p.vertices) {
      for (float x : v.position) f(x);
      for (float x : v.normal) f(x);
    }
    for (uint32_t i : p.indices) word(i);
  }
};

void grow_bounds(Bounds& b, const Primitive& p) {
  for (const Vertex& v : p.vertices) {
    float x = v.position[0], z = v.position[2];
    b.radius = std::max(b.radius, std::sqrt(x * x + z * z));
    b.height = std::max(b.height, v.position[1]);
  }
}

}  // namespace

size_t Mesh::triangles() const { return wood.triangles() + leaves.triangles(); }
size_t Mesh::vertex_count() const { return wood.vertices.size() + leaves.vertices.size(); }
uint64_t Mesh::hash() const {
  Fnv f;
  f.prim(wood);
  f.prim(leaves);
  return f.h;
}

Bounds compute_bounds(const Mesh& mesh) {
  Bounds b;
  grow_bounds(b, mesh.wood);
  grow_bounds(b, mesh.leaves);
  return b;
}

const char* error_message(Error e) {
  switch (e) {
    case Error::None: return "no error";
    case Error::UnknownSpecies: return "unknown species";
    case Error::DetailOutOfRange: return "detail must be a number in [0, 1]";
    case Error::BadLodCount: return "lod count must be in [1, 8]";
    case Error::EmptyTree: return "tree has no LOD to write";
    case Error::Io: return "could not write the output file";
  }
  return "unknown error";
}

std::vector<std::string> species_names() {
  std::vector<std::string> names;
  for (const SpeciesSpec* s : all_species()) names.emplace_back(s->name);
  return names;
}

Error generate_with(const SpeciesSpec& spec, const GeneratorModule& gen, const DrawingModule& draw,
                    uint64_t seed, double detail, int lods, Tree& out) {
  if (!(detail >= 0.0 && detail <= 1.0)) return Error::DetailOutOfRange;  // NaN fails too
  if (lods < 1 || lods > kMaxLods) return Error::BadLodCount;
  Skeleton sk = gen.grow(spec, seed);
  Tree tree;
  tree.species = spec.name;
  tree.seed = seed;
  tree.detail = detail;
  tree.components = sk.components();
  double d = detail;
  for (int k = 0; k < lods; ++k, d *= 0.5) {
    Mesh m = draw.draw(sk, spec, d);
    m.bounds = compute_bounds(m);
    tree.bounds.radius = std::max(tree.bounds.radius, m.bounds.radius);
    tree.bounds.height = std::max(tree.bounds.height, m.bounds.height);
    tree.lods.push_back(std::move(m));
  }
  out = std::move(tree);
  return Error::None;
}

Error generate(const std::string& species, uint64_t seed, double detail, int lods, Tree& out) {
  const SpeciesSpec* spec = find_species(species);
  if (!spec) return Error::UnknownSpecies;
  return generate_with(*spec, RuleGenerator{}, CylinderDrawer{}, seed, detail, lods, out);
}

}  // namespace canopy::treegen
