// modules: treegen's three replaceable modules (thesis 4.2), for callers that want to swap one.
//
//   component module  SpeciesSpec / WoodType / LeafType: the component types (trunk, branch,
//                     twig, leaf) and their proportions (length and radius relative to the parent,
//                     taper, child counts and where children sit). Presets: find_species().
//   generator module  GeneratorModule::grow(spec, seed) -> Skeleton: the placement and
//                     orientation rules (phyllotaxis yaw, pitch, up-tropism, gravity, leaves
//                     facing the sun = up). RuleGenerator is the default.
//   drawing module    DrawingModule::draw(skeleton, spec, detail) -> Mesh: wood as rings of
//                     vertices joined into tubes, leaves as single triangles, merged at low
//                     detail. CylinderDrawer is the default.
// generate_with() wires any three together; generate() in treegen.hpp uses the defaults.
// The number of component types is fixed (the thesis's only constraint).
//
// DOES NOT: validate a hand-made SpeciesSpec beyond clamping counts to sane ranges.
// THREADING: modules hold no mutable state; one instance may be used from several threads.
#pragma once

#include "treegen/detmath.hpp"
#include "treegen/treegen.hpp"

#include <array>
#include <cstdint>
#include <vector>

namespace canopy::treegen {

enum class Kind : uint8_t { Trunk, Branch, Twig, Leaf };
// How a child's length varies with where it sits on its parent (u = 0 lowest, 1 highest).
enum class Profile : uint8_t { Flat, Conical, Dome };

inline constexpr int kMaxWoodLevels = 4;

// ---- component module ---------------------------------------------------------------------------
struct WoodType {
  Kind kind = Kind::Branch;
  int nodes = 4;               // skeleton nodes along the axis (>= 2)
  float length = 0.5f;         // trunk: metres; others: fraction of the parent's length
  float length_jitter = 0.1f;  // +- fraction
  float radius = 0.5f;         // trunk: base radius, metres; others: fraction of the parent's
                               // radius where it is attached
  float taper = 0.2f;          // tip radius / base radius
  int children = 0;            // parts of the next level (the last wood level: leaves)
  int children_jitter = 0;     // +- count
  float child_t0 = 0.2f;       // children sit between these fractions of the length
  float child_t1 = 1.0f;
  Profile profile = Profile::Flat;  // this part's length over its position on the parent
  float pitch_deg = 45.0f;          // angle between this part and its parent's axis
  float pitch_jitter_deg = 10.0f;
  float yaw_step_deg = 137.5f;      // yaw between consecutive siblings (137.5: phyllotaxis)
  float yaw_jitter_deg = 20.0f;
  float up_tropism = 0.0f;          // bend toward +Y per segment
  float gravity = 0.0f;             // bend toward -Y per segment
  float wobble = 0.05f;             // random bend per segment
};

struct LeafType {
  float length = 0.2f, width = 0.1f;  // metres
  float size_jitter = 0.2f;           // +- fraction
  float t0 = 0.3f;                    // leaves sit on the last wood level from t0 to its tip
  float pitch_deg = 50.0f, pitch_jitter_deg = 15.0f;
  float offset = 0.03f;               // distance of the leaf base from the twig surface
};

// Drawing parameters per wood level (belong to the drawing module; kept with the preset so a
// preset fully describes its look).
struct DrawStyle {
  std::array<int, kMaxWoodLevels> sides{{10, 6, 4, 3}};       // ring sides at detail 1 (>= 3)
  std::array<int, kMaxWoodLevels> max_stride{{3, 2, 2, 1}};   // node stride at detail 0 (>= 1)
  int max_leaf_merge = 6;                                     // leaves per triangle at detail 0
};

struct SpeciesSpec {
  const char* name = "";
  const char* summary = "";
  int levels = 3;  // wood levels in use (1..kMaxWoodLevels); level 0 is the trunk
  std::array<WoodType, kMaxWoodLevels> wood{};
  LeafType leaf{};
  DrawStyle draw{};
};

// Preset by name; nullptr when unknown. The table is constant (thread-safe).
const SpeciesSpec* find_species(const std::string& name);
const std::vector<const SpeciesSpec*>& all_species();

// ---- generator module ---------------------------------------------------------------------------
struct SkelNode {
  detmath::Vec3 p;  // position
  detmath::Vec3 t;  // unit tangent
  detmath::Vec3 u;  // unit ring reference, perpendicular to t, transported along the part
  float r = 0;      // radius
};
struct WoodPart {
  int level = 0;
  int parent = -1;  // index into Skeleton::parts, -1 for the trunk
  uint64_t id = 0;
  uint32_t first_node = 0, node_count = 0;  // into Skeleton::nodes
};
struct Leaf {
  detmath::Vec3 base, dir, side;  // dir, side: unit, perpendicular
  float length = 0, width = 0;
};
struct Skeleton {
  std::vector<SkelNode> nodes;
  std::vector<WoodPart> parts;
  std::vector<Leaf> leaves;
  std::vector<uint32_t> leaf_groups;  // leaves of one twig are leaves[leaf_groups[i]..[i+1])
  int components() const { return static_cast<int>(parts.size() + leaves.size()); }
};

class GeneratorModule {
 public:
  virtual ~GeneratorModule() = default;
  virtual Skeleton grow(const SpeciesSpec& spec, uint64_t seed) const = 0;
};
class RuleGenerator final : public GeneratorModule {
 public:
  Skeleton grow(const SpeciesSpec& spec, uint64_t seed) const override;
};

// ---- drawing module -----------------------------------------------------------------------------
class DrawingModule {
 public:
  virtual ~DrawingModule() = default;
  // detail in [0,1]; must not change the skeleton. Mesh::bounds is filled by the caller.
  virtual Mesh draw(const Skeleton& skel, const SpeciesSpec& spec, double detail) const = 0;
};
class CylinderDrawer final : public DrawingModule {
 public:
  Mesh draw(const Skeleton& skel, const SpeciesSpec& spec, double detail) const override;
};

// Tight bounds of a mesh (max horizontal distance from the Y axis, max y).
Bounds compute_bounds(const Mesh& mesh);

// generate() with explicit modules. detail in [0,1], lods in [1, kMaxLods].
Error generate_with(const SpeciesSpec& spec, const GeneratorModule& gen, const DrawingModule& draw,
                    uint64_t seed, double detail, int lods, Tree& out);

}  // namespace canopy::treegen
