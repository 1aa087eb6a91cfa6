// treegen library: determinism, detail behaviour, triangle budgets, normals, bounds, API errors.
#include "treegen/treegen.hpp"

#include "treegen/modules.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace tg = canopy::treegen;

namespace {

tg::Tree make(const std::string& species, uint64_t seed, double detail = 1.0, int lods = 1) {
  tg::Tree t;
  EXPECT_EQ(tg::generate(species, seed, detail, lods, t), tg::Error::None) << species;
  return t;
}

std::string hex(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

float horizontal(const tg::Vertex& v) {
  return std::sqrt(v.position[0] * v.position[0] + v.position[2] * v.position[2]);
}

}  // namespace

// Golden hashes of LOD0 (Mesh::hash, FNV-1a 64 of the vertex and index bytes). They pin the
// bytes across builds, optimisation levels, compilers (checked: g++ 12 -O0/-O2, clang 14 -O3)
// and machines. They change only when the generator,
// a preset or the drawing module is changed on purpose; then regenerate deliberately with
//   build/bin/canopy-treegen --species NAME --seed N --detail D --stats
// (the "hash" field), paste the new values here and say why in the commit message.
TEST(TreegenGolden, PinnedHashes) {
  struct Case {
    const char* species;
    uint64_t seed;
    double detail;
    const char* hash;
  };
  const Case cases[] = {
      {"broadleaf", 1, 1.0, "903dac90d51f5999"},
      {"broadleaf", 42, 0.5, "2c3efbc7ebbaa8fe"},
      {"conifer", 7, 1.0, "f5335d40a510458a"},
      {"thesis-23k", 1, 1.0, "d36ecbf9bbe87370"},
      {"thesis-4k", 3, 0.25, "d54c1fc8ba3b1324"},
  };
  for (const Case& c : cases) {
    tg::Tree t = make(c.species, c.seed, c.detail);
    EXPECT_EQ(hex(t.lods[0].hash()), c.hash) << c.species << " seed " << c.seed << " detail " << c.detail;
  }
}

TEST(TreegenDeterminism, SameInputsSameBytesDifferentSeedsDiffer) {
  tg::Tree a = make("broadleaf", 9, 0.8, 3);
  tg::Tree b = make("broadleaf", 9, 0.8, 3);
  ASSERT_EQ(a.lods.size(), 3u);
  for (size_t k = 0; k < a.lods.size(); ++k) EXPECT_EQ(a.lods[k].hash(), b.lods[k].hash());
  EXPECT_NE(make("broadleaf", 10, 0.8).lods[0].hash(), a.lods[0].hash());
}

TEST(TreegenDetail, TriangleCountMonotoneAndSkeletonFixed) {
  for (const std::string& s : tg::species_names()) {
    size_t prev = 0;
    int components = -1;
    for (int step = 0; step <= 20; ++step) {
      tg::Tree t = make(s, 5, step / 20.0);
      size_t tris = t.lods[0].triangles();
      EXPECT_GE(tris, prev) << s << " detail " << step / 20.0;
      prev = tris;
      if (components >= 0) {
        EXPECT_EQ(t.components, components) << "detail changed the skeleton";
      }
      components = t.components;
    }
    EXPECT_GT(make(s, 5, 1.0).lods[0].triangles(), 2 * make(s, 5, 0.0).lods[0].triangles()) << s;
  }
}

TEST(TreegenDetail, SilhouetteStaysAcrossDetail) {
  // Same skeleton: the bounding cylinder barely moves between detail 1 and detail 0.
  tg::Tree hi = make("conifer", 3, 1.0), lo = make("conifer", 3, 0.0);
  EXPECT_NEAR(lo.lods[0].bounds.height, hi.lods[0].bounds.height, 0.02f * hi.lods[0].bounds.height);
  EXPECT_NEAR(lo.lods[0].bounds.radius, hi.lods[0].bounds.radius, 0.05f * hi.lods[0].bounds.radius);
}

TEST(TreegenBudget, EveryPresetAndSeedInWindowAtDetailOne) {
  for (const std::string& s : tg::species_names()) {
    size_t lo = SIZE_MAX, hi = 0;
    for (uint64_t seed = 0; seed < 200; ++seed) {
      tg::Tree t = make(s, seed * 7919 + 1);
      size_t tris = t.lods[0].triangles();
      lo = std::min(lo, tris);
      hi = std::max(hi, tris);
      ASSERT_GE(tris, 4000u) << s << " seed " << seed;
      ASSERT_LE(tris, 25000u) << s << " seed " << seed;
      ASSERT_GE(t.bounds.height, 8.0f) << s << " seed " << seed;
      ASSERT_LE(t.bounds.height, 20.0f) << s << " seed " << seed;
    }
    std::printf("%s: %zu..%zu triangles over 200 seeds\n", s.c_str(), lo, hi);
  }
}

TEST(TreegenBudget, ThesisModelsWithinTwoPercent) {
  for (uint64_t seed : {1u, 2u, 99u, 12345u}) {
    EXPECT_NEAR(static_cast<double>(make("thesis-23k", seed).lods[0].triangles()), 23002.0, 0.02 * 23002);
    EXPECT_NEAR(static_cast<double>(make("thesis-4k", seed).lods[0].triangles()), 4254.0, 0.02 * 4254);
  }
}

TEST(TreegenGeometry, UnitNormalsValidIndicesTwoPrimitives) {
  for (const std::string& s : tg::species_names()) {
    tg::Tree t = make(s, 11, 1.0, 3);
    for (const tg::Mesh& m : t.lods) {
      ASSERT_FALSE(m.wood.indices.empty()) << s;
      ASSERT_FALSE(m.leaves.indices.empty()) << s;
      for (const tg::Primitive* p : {&m.wood, &m.leaves}) {
        ASSERT_EQ(p->indices.size() % 3, 0u);
        for (uint32_t i : p->indices) ASSERT_LT(i, p->vertices.size());
        for (const tg::Vertex& v : p->vertices) {
          float len = std::sqrt(v.normal[0] * v.normal[0] + v.normal[1] * v.normal[1] + v.normal[2] * v.normal[2]);
          ASSERT_NEAR(len, 1.0f, 1e-4f) << s;
          for (float x : v.position) ASSERT_TRUE(std::isfinite(x));
        }
      }
    }
  }
}

TEST(TreegenGeometry, PivotAtTrunkBase) {
  tg::Tree t = make("broadleaf", 4);
  const tg::Primitive& wood = t.lods[0].wood;
  // The first ring is the trunk base: on y = 0, centred on the Y axis.
  float cx = 0, cz = 0;
  int n = 0;
  for (const tg::Vertex& v : wood.vertices) {
    if (v.position[1] != 0.0f) break;
    cx += v.position[0];
    cz += v.position[2];
    ++n;
  }
  ASSERT_GE(n, 3);
  EXPECT_NEAR(cx / n, 0.0f, 1e-4f);
  EXPECT_NEAR(cz / n, 0.0f, 1e-4f);
}

TEST(TreegenBounds, TightCylinderHoldsEveryVertexOfEveryLod) {
  for (const std::string& s : tg::species_names()) {
    for (uint64_t seed : {1u, 17u, 333u}) {
      tg::Tree t = make(s, seed, 1.0, 4);
      const tg::Bounds b = t.bounds;
      float max_r = 0, max_y = 0;
      for (size_t k = 0; k < t.lods.size(); ++k)
        for (const tg::Primitive* p : {&t.lods[k].wood, &t.lods[k].leaves})
          for (const tg::Vertex& v : p->vertices) {
            ASSERT_LE(horizontal(v), b.radius * (1 + 1e-6f)) << s << " lod " << k;
            ASSERT_GE(v.position[1], 0.0f);
            ASSERT_LE(v.position[1], b.height * (1 + 1e-6f));
            if (k == 0) {
              max_r = std::max(max_r, horizontal(v));
              max_y = std::max(max_y, v.position[1]);
            }
          }
      // No looser than needed: some LOD0 vertex within 1 % of the radius and of the height.
      EXPECT_GE(max_r, 0.99f * b.radius) << s;
      EXPECT_GE(max_y, 0.99f * b.height) << s;
      EXPECT_EQ(t.lods[0].bounds.radius, b.radius) << "tree bounds are LOD0's";
      EXPECT_EQ(t.lods[0].bounds.height, b.height);
    }
  }
}

TEST(TreegenShape, ConifersConicalBroadleavesNot) {
  // Leaf spread in the lowest third of the crown vs the top third.
  auto ratio = [](const tg::Tree& t) {
    float h = t.bounds.height, low = 0, top = 0;
    for (const tg::Vertex& v : t.lods[0].leaves.vertices) {
      float y = v.position[1];
      if (y > 0.25f * h && y < 0.45f * h) low = std::max(low, horizontal(v));
      if (y > 0.85f * h) top = std::max(top, horizontal(v));
    }
    return low / std::max(top, 1e-3f);
  };
  for (uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    EXPECT_GT(ratio(make("conifer", seed)), 2.0f) << seed;
    EXPECT_LT(ratio(make("broadleaf", seed)), 2.0f) << seed;
  }
}

TEST(TreegenLods, LowerDetailPerLodSameSkeleton) {
  tg::Tree t = make("thesis-23k", 2, 1.0, 4);
  ASSERT_EQ(t.lods.size(), 4u);
  for (size_t k = 1; k < t.lods.size(); ++k) EXPECT_LT(t.lods[k].triangles(), t.lods[k - 1].triangles());
  // LOD k equals a fresh tree at detail 0.5^k.
  EXPECT_EQ(t.lods[2].hash(), make("thesis-23k", 2, 0.25).lods[0].hash());
}

TEST(TreegenApi, BadInputsGiveNamedErrorsAndLeaveOutputAlone) {
  tg::Tree t;
  t.species = "untouched";
  EXPECT_EQ(tg::generate("no-such-tree", 1, 1.0, 1, t), tg::Error::UnknownSpecies);
  EXPECT_EQ(tg::generate("", 1, 1.0, 1, t), tg::Error::UnknownSpecies);
  EXPECT_EQ(tg::generate("broadleaf", 1, -0.01, 1, t), tg::Error::DetailOutOfRange);
  EXPECT_EQ(tg::generate("broadleaf", 1, 1.01, 1, t), tg::Error::DetailOutOfRange);
  EXPECT_EQ(tg::generate("broadleaf", 1, std::nan(""), 1, t), tg::Error::DetailOutOfRange);
  EXPECT_EQ(tg::generate("broadleaf", 1, std::numeric_limits<double>::infinity(), 1, t), tg::Error::DetailOutOfRange);
  EXPECT_EQ(tg::generate("broadleaf", 1, 1.0, 0, t), tg::Error::BadLodCount);
  EXPECT_EQ(tg::generate("broadleaf", 1, 1.0, tg::kMaxLods + 1, t), tg::Error::BadLodCount);
  EXPECT_EQ(t.species, "untouched");
  EXPECT_TRUE(t.lods.empty());
  EXPECT_STRNE(tg::error_message(tg::Error::UnknownSpecies), tg::error_message(tg::Error::Io));
}

TEST(TreegenApi, SpeciesListHasRequiredPresets) {
  auto names = tg::species_names();
  for (const char* want : {"broadleaf", "conifer", "thesis-23k", "thesis-4k"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  tg::Tree t;
  EXPECT_EQ(tg::generate("conifer", UINT64_MAX, 0.0, tg::kMaxLods, t), tg::Error::None);
  EXPECT_EQ(t.lods.size(), static_cast<size_t>(tg::kMaxLods));
}

namespace {
// A drawing module that draws only leaves, to show the modules swap independently.
class LeavesOnly final : public tg::DrawingModule {
 public:
  tg::Mesh draw(const tg::Skeleton& sk, const tg::SpeciesSpec& spec, double detail) const override {
    tg::Mesh m = tg::CylinderDrawer{}.draw(sk, spec, detail);
    m.wood = {};
    return m;
  }
};
}  // namespace

TEST(TreegenModules, DrawingModuleSwapsWithoutTouchingTheSkeleton) {
  const tg::SpeciesSpec* spec = tg::find_species("broadleaf");
  ASSERT_NE(spec, nullptr);
  tg::Tree normal, custom;
  ASSERT_EQ(tg::generate_with(*spec, tg::RuleGenerator{}, tg::CylinderDrawer{}, 8, 1.0, 1, normal), tg::Error::None);
  ASSERT_EQ(tg::generate_with(*spec, tg::RuleGenerator{}, LeavesOnly{}, 8, 1.0, 1, custom), tg::Error::None);
  EXPECT_TRUE(custom.lods[0].wood.vertices.empty());
  EXPECT_EQ(custom.lods[0].leaves.indices, normal.lods[0].leaves.indices);
  EXPECT_EQ(custom.components, normal.components);
  // Component module: a modified preset changes only what it should.
  tg::SpeciesSpec bushy = *spec;
  bushy.wood[3].children += 4;
  bushy.wood[3].children_jitter = 0;
  tg::Tree more;
  ASSERT_EQ(tg::generate_with(bushy, tg::RuleGenerator{}, tg::CylinderDrawer{}, 8, 1.0, 1, more), tg::Error::None);
  EXPECT_GT(more.lods[0].leaves.triangles(), normal.lods[0].leaves.triangles());
  EXPECT_EQ(more.lods[0].wood.indices.size(), normal.lods[0].wood.indices.size());
}

TEST(TreegenDetmath, PolynomialSinCosAccurate) {
  for (int i = -1000; i <= 1000; ++i) {
    double x = i * 0.0137;
    EXPECT_NEAR(tg::detmath::sin_poly(x), std::sin(x), 1e-9);
    EXPECT_NEAR(tg::detmath::cos_poly(x), std::cos(x), 1e-9);
  }
  tg::detmath::Rng a = tg::detmath::stream(5, 1), b = tg::detmath::stream(5, 2);
  EXPECT_NE(a.next(), b.next());
  for (int i = 0; i < 1000; ++i) {
    float u = a.uniform();
    ASSERT_GE(u, 0.0f);
    ASSERT_LT(u, 1.0f);
    int k = a.int_range(-2, 3);
    ASSERT_GE(k, -2);
    ASSERT_LE(k, 3);
  }
}
