// treegen: seeded, bit-exact procedural trees for Canopy (the thesis's modular generator, ch. 4).
//
// PURPOSE
//   Grows a tree skeleton from a species preset and a seed, then meshes it at a detail level in
//   [0,1] into two primitives (wood: tapered cylinders, leaves: single triangles), with normals,
//   the pivot at the trunk base (0,0,0), Y up, metres, and a tight upright bounding cylinder.
//   Several LODs share one skeleton; only the meshing changes (ring sides, segment stride, leaf
//   merging), so the silhouette stays and the triangle count rises monotonically with detail.
//
// USAGE
//   canopy::treegen::Tree tree;
//   if (auto e = generate("broadleaf", 7, 1.0, 3, tree); e != Error::None) { error_message(e); }
//   tree.lods[0].wood / .leaves   -> vertices (24-byte Vertex) + 32-bit triangle-list indices
//   tree.bounds                   -> cylinder (radius, height) around +Y through the pivot
//   write_glb(tree, "oak.glb", &msg);   // nodes _LOD0.._LODn, atomic (temp file + rename)
//   Lower level (swap a module): see treegen/modules.hpp.
//
// DETERMINISM
//   Same (species, seed, detail, lods) -> same mesh bytes and Mesh::hash() on any IEEE-754 machine:
//   own integer PRNG (splitmix64, one stream per component from seed + component id), own
//   polynomial sin/cos, only + - * / sqrt in anything that feeds the mesh, -ffp-contract=off.
//
// DOES NOT
//   no GL, no textures/UVs/colours (the renderer colours wood and leaves per primitive), no roots,
//   no animation, no file reading.
//
// THREADING
//   Every function is reentrant: no global mutable state. Different threads may generate and write
//   different trees at the same time; one Tree must not be written to while another thread reads it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace canopy::treegen {

struct Vertex {
  float position[3];
  float normal[3];  // unit length
};
static_assert(sizeof(Vertex) == 24, "Vertex must be tightly packed");

// Triangle list; indices refer to `vertices` of the same primitive.
struct Primitive {
  std::vector<Vertex> vertices;
  std::vector<uint32_t> indices;
  size_t triangles() const { return indices.size() / 3; }
};

// Upright cylinder: axis +Y through the pivot (0,0,0) = trunk base, from y = 0 to y = height.
struct Bounds {
  float radius = 0.0f;
  float height = 0.0f;
};

struct Mesh {
  Primitive wood, leaves;
  Bounds bounds;  // tight bounds of this mesh's own vertices
  size_t triangles() const;
  size_t vertex_count() const;
  // FNV-1a 64 over wood vertices, wood indices, leaf vertices, leaf indices, every float/uint32
  // taken as its 4 little-endian bytes (so the value is the same on any machine).
  uint64_t hash() const;
};

struct Tree {
  std::string species;
  uint64_t seed = 0;
  double detail = 1.0;      // detail of LOD0
  std::vector<Mesh> lods;   // lods[0] at `detail`, lods[k] at detail * 0.5^k; same skeleton
  Bounds bounds;            // LOD0's bounds, grown to hold every LOD (in practice equal to LOD0's)
  int components = 0;       // skeleton components: trunk + branches + twigs + leaves
};

enum class Error {
  None = 0,
  UnknownSpecies,    // species name not in species_names()
  DetailOutOfRange,  // detail not a finite number in [0,1]
  BadLodCount,       // lods outside [1, kMaxLods]
  EmptyTree,         // write_*: the tree has no LOD
  Io,                // write_*: could not create, write or rename the file (see detail_msg)
};

inline constexpr int kMaxLods = 8;

// One-line, human-readable text for an Error (never null).
const char* error_message(Error e);

// Preset names, in a fixed order: "broadleaf", "conifer", "thesis-23k", "thesis-4k".
std::vector<std::string> species_names();

// Grows and meshes a tree. `out` is only modified on success.
Error generate(const std::string& species, uint64_t seed, double detail, int lods, Tree& out);

// glTF 2.0 binary: one scene, nodes "_LOD0".."_LODn" (one mesh each, primitives wood then leaves,
// materials "wood"/"leaves"), interleaved POSITION+NORMAL, uint16 indices when a primitive has at
// most 65,535 vertices, uint32 past that. Scene extras: species, seed, bounds_radius,
// bounds_height. Written to a temp file in the same folder, then renamed over `path`.
// On Error::Io, *detail_msg (when not null) gets a one-line reason naming the path.
Error write_glb(const Tree& tree, const std::string& path, std::string* detail_msg);

// Wavefront OBJ of LOD0 (objects "wood" and "leaves", v/vn/f), written atomically like write_glb.
Error write_obj(const Tree& tree, const std::string& path, std::string* detail_msg);

}  // namespace canopy::treegen
