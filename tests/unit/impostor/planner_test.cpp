#include "impostor/planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "impostor/importance.hpp"
#include "impostor/metrics.hpp"
#include "impostor/recording_device.hpp"

namespace canopy::impostor {
namespace {

// Deterministic planner setup: no random or secondary term, no overhead charge, no fades.
Config quiet_config() {
  Config c;
  c.wr = -1.0f;
  c.ws = -1.0f;
  c.ignore_overhead = true;
  c.transition_ms = -1.0f;
  // Most tests pin the bakes with budgets that would fit the whole view true (trees cost 1 ms
  // each unless told otherwise); WholeViewDrawnTrueWhenItFits tests that rule.
  c.all_true_fraction = -1.0f;
  return c;
}

Camera camera_at(glm::vec3 pos, glm::vec3 forward = {0, 0, -1}) {
  Camera c;
  c.position = pos;
  c.forward = forward;
  c.vfov_deg = 60.0f;
  c.width_px = 800;
  c.height_px = 600;
  c.near_m = 0.1f;
  return c;
}

VisibleObject tree(std::uint32_t id, glm::vec3 centre, std::uint32_t model = 0, int lods = 1) {
  VisibleObject o;
  o.object = id;
  o.model = model;
  o.lod_count = lods;
  o.centre = centre;
  o.radius = 2.0f;
  o.height = 8.0f;
  return o;
}

FrameInput input(const Camera& cam, const std::vector<VisibleObject>& objs, float budget,
                 double now = 0.0) {
  FrameInput in;
  in.camera = cam;
  in.objects = objs;
  in.budget_ms = budget;
  in.now_ms = now;
  return in;
}

// Ten trees of ten different models in a row 50 m ahead (no sharing possible).
std::vector<VisibleObject> row_of_ten() {
  std::vector<VisibleObject> v;
  for (std::uint32_t i = 0; i < 10; ++i) {
    v.push_back(tree(i, {-20.0f + 4.0f * static_cast<float>(i), 0.0f, -50.0f}, i));
  }
  return v;
}

bool finite_plan(const FramePlan& p) {
  for (const DrawItem& d : p.draws) {
    if (!std::isfinite(d.quality) || !std::isfinite(d.importance) || !std::isfinite(d.blend))
      return false;
  }
  for (const BakeItem& b : p.bakes) {
    if (!std::isfinite(b.request.distance) || !std::isfinite(b.benefit)) return false;
  }
  return std::isfinite(p.scene_quality) && std::isfinite(p.planned_ms) &&
         std::isfinite(p.free_ms) && std::isfinite(p.carry_out_ms);
}

TEST(ImpostorPlanner, EmptyScene) {
  RecordingDevice dev;
  Planner planner(quiet_config());
  const std::vector<VisibleObject> none;
  const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), none, 16.0f), dev);
  EXPECT_TRUE(p.draws.empty());
  EXPECT_TRUE(p.bakes.empty());
  EXPECT_FLOAT_EQ(p.scene_quality, 1.0f);
  EXPECT_TRUE(dev.calls.empty());
}

TEST(ImpostorPlanner, BudgetRespectedAndCarriedOver) {
  Config c = quiet_config();
  c.initial_bake_ms = 1.0f;
  c.initial_true_ms = 0.5f;  // quad 0.002 (default)
  RecordingDevice dev;
  Planner planner(c);
  const auto objs = row_of_ten();
  // Frame 1: nothing cached, all ten drawn true: 10*0.5 = 5 ms; free = 8 - 5 = 3 ms.
  // A bake costs 1 ms and saves 0.5 - 0.002 = 0.498 ms of true drawing: 0.502 ms net.
  // 3 / 0.502 = 5.98 -> 5 bakes; planned = 5 quads*0.002 + 5 true*0.5 + 5 bakes*1 = 7.51 ms.
  const FramePlan& p1 = planner.plan(input(camera_at({0, 0, 0}), objs, 8.0f), dev);
  EXPECT_NEAR(p1.free_ms, 3.0f, 1e-5f);
  ASSERT_EQ(p1.bakes.size(), 5u);
  EXPECT_EQ(p1.forced_bakes, 0u);
  EXPECT_EQ(dev.count(RecordingDevice::Op::bake), 5u);
  EXPECT_NEAR(p1.planned_ms, 7.51f, 1e-4f);
  EXPECT_LE(p1.planned_ms, p1.budget_ms + p1.carry_in_ms);
  EXPECT_NEAR(p1.carry_out_ms, 0.49f, 1e-4f);
  // The greedy took the best benefit/time: the five most important (most central) trees.
  std::vector<float> tau;
  for (const DrawItem& d : p1.draws) tau.push_back(d.importance);
  std::sort(tau.begin(), tau.end(), std::greater<>());
  for (const BakeItem& b : p1.bakes) EXPECT_GE(p1.draws[b.request.object].importance, tau[4]);
  EXPECT_EQ(p1.impostors, 5u);
  EXPECT_EQ(p1.fallbacks, 5u);

  // Frame 2: carry-in 0.49; five impostors already perfect (q = 1, no benefit), five still true:
  // draw = 5*0.002 + 5*0.5 = 2.51, free = 8 + 0.49 - 2.51 = 5.98 -> the remaining five bakes.
  const FramePlan& p2 = planner.plan(input(camera_at({0, 0, 0}), objs, 8.0f, 16.0), dev);
  EXPECT_NEAR(p2.carry_in_ms, 0.49f, 1e-4f);
  EXPECT_NEAR(p2.free_ms, 5.98f, 1e-4f);
  EXPECT_EQ(p2.bakes.size(), 5u);
  EXPECT_EQ(p2.impostors, 10u);
  EXPECT_LE(p2.planned_ms, p2.budget_ms + p2.carry_in_ms + 1e-4f);

  // Frame 3: zero motion, everything perfect: nothing to do, even with the never-starve rule.
  const FramePlan& p3 = planner.plan(input(camera_at({0, 0, 0}), objs, 8.0f, 32.0), dev);
  EXPECT_TRUE(p3.bakes.empty());
  EXPECT_NEAR(p3.scene_quality, 1.0f, 1e-6f);
  // Carry is bounded by carry_max_fraction * budget = 4 ms.
  EXPECT_LE(p3.carry_out_ms, 4.0f);
}

TEST(ImpostorPlanner, MeasuredFrameTimeCorrectsTheCarry) {
  RecordingDevice dev;
  Planner planner(quiet_config());
  const auto objs = row_of_ten();
  planner.plan(input(camera_at({0, 0, 0}), objs, 10.0f), dev);
  FrameInput in = input(camera_at({0, 0, 0}), objs, 10.0f, 16.0);
  in.last_frame_ms = 12.0f;  // allotted 10, took 12: carry -2
  EXPECT_NEAR(planner.plan(in, dev).carry_in_ms, -2.0f, 1e-5f);
  // A stall: 20 over the budget, of which one frame passes on at most 0.5 * 10.
  in.last_frame_ms = 30.0f;
  EXPECT_NEAR(planner.plan(in, dev).carry_in_ms, -7.0f, 1e-5f);
  in.last_frame_ms = 7.0f;  // 3 under the budget: 3 of the 7 repaid
  EXPECT_NEAR(planner.plan(in, dev).carry_in_ms, -4.0f, 1e-5f);
  in.last_frame_ms = 5.0f;  // 5 under: the debt is repaid and 1 saved
  EXPECT_NEAR(planner.plan(in, dev).carry_in_ms, 1.0f, 1e-5f);
}

TEST(ImpostorPlanner, DebtIsBoundedByDebtMaxAndSavingsByCarryMax) {
  RecordingDevice dev;
  Config c = quiet_config();
  c.debt_max_fraction = 1.2f;
  Planner planner(c);
  const auto objs = row_of_ten();
  planner.plan(input(camera_at({0, 0, 0}), objs, 10.0f), dev);
  FrameInput in = input(camera_at({0, 0, 0}), objs, 10.0f, 16.0);
  in.last_frame_ms = 14.0f;  // 4 over, frame after frame: -4, -8, then -12 (1.2 * 10)
  for (float expected : {-4.0f, -8.0f, -12.0f, -12.0f})
    EXPECT_NEAR(planner.plan(in, dev).carry_in_ms, expected, 1e-5f);
  in.last_frame_ms = 6.0f;  // 4 under: repaid at 4 a frame, savings stop at 0.5 * 10
  for (float expected : {-8.0f, -4.0f, 0.0f, 4.0f, 5.0f, 5.0f})
    EXPECT_NEAR(planner.plan(in, dev).carry_in_ms, expected, 1e-5f);
  // Below carry_max_fraction, debt_max_fraction does not bound the debt more than the savings.
  c.debt_max_fraction = 0.1f;
  Planner equal(c);
  equal.plan(input(camera_at({0, 0, 0}), objs, 10.0f), dev);
  in.last_frame_ms = 14.0f;
  for (float expected : {-4.0f, -5.0f})
    EXPECT_NEAR(equal.plan(in, dev).carry_in_ms, expected, 1e-5f);
  // A frame without the last one's time (the stream's still frame) takes no debt along.
  in.last_frame_ms = 0.0f;
  const FramePlan& still = equal.plan(in, dev);
  EXPECT_GE(still.carry_in_ms, 0.0f);
  EXPECT_LE(still.carry_in_ms, 0.5f * 10.0f);
}

TEST(ImpostorPlanner, ASteadyUnplannedCostIsAbsorbedByTheCarry) {
  // The caller spends 3 ms per frame that the plan never sees (a readback): with the carry
  // taken against the time allotted, the allotment settles at budget - 3 and the measured
  // frame at the budget, instead of alternating around budget + 1.5.
  RecordingDevice dev;
  Planner planner(quiet_config());
  const auto objs = row_of_ten();
  FrameInput in = input(camera_at({0, 0, 0}), objs, 10.0f);
  planner.plan(in, dev);
  float allotted = 10.0f;
  for (int f = 0; f < 6; ++f) {
    in.last_frame_ms = allotted + 3.0f;
    in.now_ms += 100.0;
    const FramePlan& p = planner.plan(in, dev);
    allotted = p.budget_ms + p.carry_in_ms;
  }
  EXPECT_NEAR(allotted, 7.0f, 1e-4f);
}

TEST(ImpostorPlanner, NeverStarveWhenCriticalObjectsEatTheBudget) {
  for (int min_bakes : {0, -1}) {
    Config c = quiet_config();
    c.initial_true_ms = 10.0f;
    c.min_bakes_per_frame = min_bakes;  // 0 = default (1), -1 = off
    c.min_bake_fraction = -1.0f;        // this test is about the bake count rule alone
    RecordingDevice dev;
    Planner planner(c);
    // Three trees 3 m away (c = sqrt(2^2+4^2) = 4.47, within 1.25c): critical, 30 ms of true
    // drawing against a 10 ms budget; one far tree without an impostor.
    std::vector<VisibleObject> objs = {tree(0, {3, 0, 0}), tree(1, {-3, 0, 0}), tree(2, {0, 0, 3}),
                                       tree(3, {0, 0, -60}, 1)};
    const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 10.0f), dev);
    EXPECT_EQ(p.critical, 3u);
    EXPECT_LT(p.free_ms, 0.0f);
    if (min_bakes == 0) {
      ASSERT_EQ(p.bakes.size(), 1u);
      EXPECT_TRUE(p.bakes[0].forced);
      EXPECT_EQ(p.forced_bakes, 1u);
      EXPECT_EQ(p.bakes[0].request.object, 3u);
      EXPECT_EQ(p.draws[3].current.kind, Kind::impostor);
    } else {
      EXPECT_TRUE(p.bakes.empty());
      EXPECT_TRUE(p.draws[3].fallback);
    }
  }
}

TEST(ImpostorPlanner, MinBakeFractionReservesBakeTimeWhenDrawsFillTheFrame) {
  // Three critical trees (model 0) cost 3 x 10 ms against a 20 ms budget: free time is
  // negative. Five far trees of model 1 have no impostor; a bake costs 2 ms and saves drawing
  // the tree true (learned: `far_true_ms`) minus its quad (0.002 ms).
  // - far trees at 1 ms: the floor is min(0.3 x 20 = 6, unbaked 5 x 1 = 5) = 5 ms; each bake
  //   nets 2 - 0.998 = 1.002 ms, so 4 fit (4.008; a fifth would make 5.01);
  // - far trees at 0.5 ms: the floor is capped by their 2.5 ms of drawing, so one bake
  //   (1.502 net) fits and a second (3.004) does not;
  // - no floor: only the one forced bake.
  struct Case {
    float fraction, far_true_ms;
    size_t bakes;
    bool forced;
  };
  for (const Case& k :
       {Case{0.3f, 1.0f, 4, false}, Case{0.3f, 0.5f, 1, false}, Case{-1.0f, 1.0f, 1, true}}) {
    Config c = quiet_config();
    c.initial_true_ms = 10.0f;
    c.initial_bake_ms = 2.0f;
    c.min_bake_fraction = k.fraction;
    RecordingDevice dev;
    Planner planner(c);
    planner.cost().observe_true(1, 0, k.far_true_ms);
    std::vector<VisibleObject> objs = {tree(0, {3, 0, 0}), tree(1, {-3, 0, 0}), tree(2, {0, 0, 3})};
    for (uint32_t i = 0; i < 5; ++i) {
      objs.push_back(tree(3 + i, {float(i) * 12.0f - 24.0f, 0, -60}, 1));
      objs.back().yaw_deg = 72.0f * float(i);  // seen from 72 degrees apart: no impostor serves two
    }
    const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 20.0f), dev);
    EXPECT_EQ(p.critical, 3u);
    EXPECT_LT(p.free_ms, 0.0f);
    EXPECT_NEAR(p.unbaked_draw_ms, 5.0f * k.far_true_ms, 1e-4f);
    ASSERT_EQ(p.bakes.size(), k.bakes)
        << "fraction " << k.fraction << ", far trees " << k.far_true_ms << " ms";
    for (const BakeItem& b : p.bakes) EXPECT_EQ(b.forced, k.forced);
  }
}

TEST(ImpostorPlanner, ABakeServesTheTreesBesideItThisFrame) {
  // MinBakeFraction's frame, with eight far trees of model 1 (no impostor yet) 60 m ahead, 1 m
  // apart: within 4 degrees of each other, so one impostor is usable for all of them.
  // - Seen from 45 degrees apart (yaws), none can serve another: the 6 ms floor (0.3 x 20,
  //   below their 8 ms of drawing) pays for 5 bakes at 2 - 0.998 ms net, and 3 trees are drawn
  //   true for want of an impostor.
  // - Seen alike, the first bake also saves the other seven trees' true draws (7 x 0.998 ms):
  //   it nets 1.002 - 6.986 = -5.984 ms, which leaves 11.984 ms. The others now gain only
  //   what their own impostor adds to the shared one's quality, and save no draw: 2 ms each,
  //   so 5 more fit (1.984 ms left). 6 bakes, and every tree is drawn as an impostor.
  for (bool shared : {false, true}) {
    Config c = quiet_config();
    c.initial_true_ms = 10.0f;
    c.initial_bake_ms = 2.0f;
    c.min_bake_fraction = 0.3f;
    RecordingDevice dev;
    Planner planner(c);
    planner.cost().observe_true(1, 0, 1.0f);
    std::vector<VisibleObject> objs = {tree(0, {3, 0, 0}), tree(1, {-3, 0, 0}), tree(2, {0, 0, 3})};
    for (uint32_t i = 0; i < 8; ++i) {
      objs.push_back(tree(3 + i, {float(i) - 3.5f, 0, -60}, 1));
      if (!shared) objs.back().yaw_deg = 45.0f * float(i);
    }
    const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 20.0f), dev);
    EXPECT_EQ(p.critical, 3u);
    EXPECT_NEAR(p.unbaked_draw_ms, 8.0f, 1e-4f);
    if (!shared) {
      EXPECT_EQ(p.bakes.size(), 5u);
      EXPECT_EQ(p.fallbacks, 3u);
      continue;
    }
    EXPECT_EQ(p.bakes.size(), 6u);
    EXPECT_EQ(p.fallbacks, 0u);
    for (std::size_t i = 3; i < p.draws.size(); ++i) {
      EXPECT_EQ(p.draws[i].current.kind, Kind::impostor) << "tree " << i;
      EXPECT_GT(p.draws[i].quality, 0.8f) << "tree " << i;  // 4 degrees off at worst
    }
  }
}

TEST(ImpostorPlanner, CoarseLodsAreBakedForFarTreesNotNearOnes) {
  // Model 0 with three LODs of quality 1, 0.49, 0.37 whose bakes cost 1.2, 1.0 and 0.9 ms.
  // Weights 1/0.5/1/0.5 (sum 3); a fresh impostor has dir = persp = res = 1, so q = (2 +
  // gamma_lod) / 3 and, with nothing drawn true to save, ratio = q * tau / time. tan_half_h =
  // tan(30) * 4/3 = 0.770, so ri* = 800 * 8 / (2 d 0.770):
  // - near, d = 12: ri* = 346. On screen: LOD1 e = 0.51 * 346 >= 128 and LOD2 too, q = 2/3;
  //   ratios 1/1.2 = 0.83, 0.67/1.0, 0.67/0.9 = 0.74: LOD 0. Plain (off): q = 0.83 and 0.79,
  //   ratios 0.83, 0.83, 0.88: LOD 2.
  // - far, d = 80: ri* = 52. LOD1 e = 26.5, gamma 0.793, q = 0.931; LOD2 e = 32.8, gamma
  //   0.744, q = 0.915; ratios 0.83, 0.93, 1.02: LOD 2 (and LOD 2 with the plain form).
  for (float k : {0.0f, -1.0f}) {  // default (128 px), off
    Config c = quiet_config();
    c.k_lod_px = k;
    c.critical_threshold = 1.0f;  // only the distance rule: both trees are planned
    c.initial_true_ms = 1e-3f;    // nothing drawn true worth saving
    RecordingDevice dev;
    Planner planner(c);
    planner.set_lod_quality(0, {1.0f, 0.49f, 0.37f});
    planner.cost().observe_bake(0, 0, 1.2f);
    planner.cost().observe_bake(0, 1, 1.0f);
    planner.cost().observe_bake(0, 2, 0.9f);
    std::vector<VisibleObject> objs = {tree(0, {0, 0, -12}, 0, 3), tree(1, {4, 0, -80}, 0, 3)};
    objs[1].yaw_deg = 90.0f;  // so the near tree's impostor cannot serve it
    const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 50.0f), dev);
    ASSERT_EQ(p.bakes.size(), 2u) << "k " << k;
    for (const BakeItem& b : p.bakes) {
      const bool near = b.request.object == 0;
      EXPECT_EQ(b.request.lod, near && k == 0.0f ? 0 : 2) << (near ? "near" : "far") << ", k " << k;
    }
  }
}

TEST(ImpostorPlanner, NoForcedBakeWhenEveryImpostorIsGood) {
  // Frame 1 bakes the far tree (60 m ahead, LOD 0, q = 1). Frame 2: the camera steps 1 m
  // aside (direction error atan(1/60) = 0.95 deg: gamma_dir 0.952, q about 0.98) and three
  // critical trees eat the budget. A re-bake would gain about 0.02, below forced_min_gain
  // (0.25): no bake is forced. With the gate off, any gain is forced.
  for (float gate : {0.0f, -1.0f}) {
    Config c = quiet_config();
    c.initial_true_ms = 10.0f;
    c.min_bake_fraction = -1.0f;
    c.forced_min_gain = gate;
    RecordingDevice dev;
    Planner planner(c);
    const FramePlan& p1 =
        planner.plan(input(camera_at({0, 0, 0}), {tree(3, {0, 0, -60}, 1)}, 100.0f, 0.0), dev);
    ASSERT_EQ(p1.bakes.size(), 1u);
    const std::vector<VisibleObject> objs = {tree(0, {4, 0, 0}), tree(1, {-2, 0, 0}),
                                             tree(2, {1, 0, 3}), tree(3, {0, 0, -60}, 1)};
    const FramePlan& p2 = planner.plan(input(camera_at({1, 0, 0}), objs, 10.0f, 16.0), dev);
    EXPECT_EQ(p2.critical, 3u);
    EXPECT_LT(p2.free_ms, 0.0f);
    EXPECT_EQ(p2.draws[3].current.kind, Kind::impostor);
    if (gate == 0.0f) {
      EXPECT_TRUE(p2.bakes.empty());
      EXPECT_GT(p2.draws[3].quality, 0.95f);  // the old impostor, still good
      EXPECT_LT(p2.draws[3].quality, 0.999f);
    } else {
      ASSERT_EQ(p2.bakes.size(), 1u);
      EXPECT_TRUE(p2.bakes[0].forced);
    }
  }
}

TEST(ImpostorPlanner, FloorBoundWhenTheDrawsAloneExceedTheBudget) {
  Config c = quiet_config();
  c.initial_true_ms = 0.5f;  // ten trees with no impostor: 5 ms of fallback draws
  const auto objs = row_of_ten();
  {
    RecordingDevice dev;
    Planner planner(c);
    EXPECT_FALSE(planner.plan(input(camera_at({0, 0, 0}), objs, 8.0f), dev).floor_bound);
  }
  RecordingDevice dev;
  Planner planner(c);
  const FramePlan& p1 = planner.plan(input(camera_at({0, 0, 0}), objs, 4.0f), dev);
  EXPECT_TRUE(p1.floor_bound) << "5 ms of draws in a 4 ms budget";
  EXPECT_LT(p1.free_ms, 0.0f);
  ASSERT_EQ(p1.bakes.size(), 1u) << "the never-starve bake";
  // The frame came in at 1 ms: 2 ms are carried (half a budget at most), so there is free time,
  // but nine fallbacks (4.5 ms) still exceed the budget itself: floor-bound all the same.
  FrameInput in = input(camera_at({0, 0, 0}), objs, 4.0f, 16.0);
  in.last_frame_ms = 1.0f;
  const FramePlan& p2 = planner.plan(in, dev);
  EXPECT_NEAR(p2.carry_in_ms, 2.0f, 1e-5f);
  // The draws as analysed, before this frame's bake: budget + carry - free (no overhead charged).
  EXPECT_NEAR(p2.budget_ms + p2.carry_in_ms - p2.free_ms, 9 * 0.5f + 0.002f, 1e-4f);
  EXPECT_GT(p2.free_ms, 0.0f);
  EXPECT_TRUE(p2.floor_bound);
}

TEST(ImpostorPlanner, ZeroBudgetStillBakesOnePerFrame) {
  RecordingDevice dev;
  Planner planner(quiet_config());
  const auto objs = row_of_ten();
  for (int f = 0; f < 3; ++f) {
    const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 0.0f, 16.0 * f), dev);
    EXPECT_EQ(p.bakes.size(), 1u);
    EXPECT_TRUE(finite_plan(p));
  }
}

TEST(ImpostorPlanner, CriticalThreshold) {
  // A centred tree at 50 m: alpha = 8*4*1.3333/(4*2500*tan^2(hfov/2) = 0.59259) = 0.0072,
  // dn/d = 0.002, centring 1: tau = g = (0.0072 + 0.001 + 0.5)/2 = 0.2541.
  const std::vector<VisibleObject> objs = {tree(0, {0, 0, -50})};
  for (float threshold : {0.7f, 0.25f}) {
    Config c = quiet_config();
    c.critical_threshold = threshold;
    RecordingDevice dev;
    Planner planner(c);
    const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 16.0f), dev);
    EXPECT_NEAR(p.draws[0].importance, 0.2541f, 1e-3f);
    const bool critical = threshold < 0.2541f;
    EXPECT_EQ(p.draws[0].critical, critical) << threshold;
    EXPECT_EQ(p.draws[0].current.kind, critical ? Kind::true_geometry : Kind::impostor);
    if (critical) {
      EXPECT_EQ(p.draws[0].current.lod, 0);
      EXPECT_TRUE(p.bakes.empty());
    }
  }
}

TEST(ImpostorPlanner, CameraInsideOrOnTheCylinderIsTrue) {
  Config c = quiet_config();
  c.critical_threshold = 1.0f;  // importance alone never makes anything critical
  RecordingDevice dev;
  Planner planner(c);
  // Tree at the origin, radius 2, height 8 (y in [-4, 4]).
  const std::vector<VisibleObject> objs = {tree(0, {0, 0, 0})};
  for (glm::vec3 eye :
       {glm::vec3(0, 0, 0), glm::vec3(2, 0, 0), glm::vec3(0, 4, 0), glm::vec3(1, -3, 1)}) {
    const FramePlan& p = planner.plan(input(camera_at(eye), objs, 16.0f), dev);
    EXPECT_TRUE(p.draws[0].critical) << eye.x << "," << eye.y;
    EXPECT_EQ(p.draws[0].current.kind, Kind::true_geometry);
    EXPECT_TRUE(p.bakes.empty());
    EXPECT_TRUE(finite_plan(p));
  }
  EXPECT_EQ(dev.count(RecordingDevice::Op::bake), 0u);
}

TEST(ImpostorPlanner, EvictionNeverRemovesAProtectedEntry) {
  Config c = quiet_config();
  c.cache_mb = 0.0105f;  // two 32x32 impostors (2*5462 bytes)
  c.max_texels = 32;
  RecordingDevice dev;
  Planner planner(c);
  const Camera cam = camera_at({0, 0, 0});
  std::vector<VisibleObject> objs = {tree(0, {-5, 0, -80}, 0), tree(1, {5, 0, -80}, 1)};
  const FramePlan& p1 = planner.plan(input(cam, objs, 50.0f), dev);
  ASSERT_EQ(p1.bakes.size(), 2u);
  const EntryId a = p1.draws[0].current.entry;
  const EntryId b = p1.draws[1].current.entry;
  // Frame 2: a third model appears; both entries are best fits of visible objects.
  objs.push_back(tree(2, {0, 0, -80}, 2));
  const FramePlan& p2 = planner.plan(input(cam, objs, 50.0f, 16.0), dev);
  EXPECT_TRUE(planner.cache().valid(a));
  EXPECT_TRUE(planner.cache().valid(b));
  EXPECT_EQ(p2.failed_bakes, 1u);
  EXPECT_TRUE(p2.draws[2].fallback);
  EXPECT_EQ(dev.count(RecordingDevice::Op::release), 0u);
  // Frame 3: tree 0 leaves the view: its impostor may go, tree 1's may not.
  objs.erase(objs.begin());
  const FramePlan& p3 = planner.plan(input(cam, objs, 50.0f, 32.0), dev);
  EXPECT_EQ(p3.bakes.size(), 1u);
  EXPECT_FALSE(planner.cache().valid(a));
  EXPECT_TRUE(planner.cache().valid(b));
  EXPECT_EQ(p3.draws[1].current.kind, Kind::impostor);
  EXPECT_LE(planner.cache().used_bytes(), planner.cache().budget_bytes());
}

TEST(ImpostorPlanner, MemoryBudgetNeverExceededOnARandomFlight) {
  Config c;
  c.cache_mb = 2.0f;
  c.transition_ms = 200.0f;
  RecordingDevice dev;
  dev.keep_calls = false;
  Planner planner(c);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-60.0f, 60.0f);
  std::vector<VisibleObject> objs;
  for (std::uint32_t i = 0; i < 60; ++i) {
    VisibleObject o = tree(i, {u(rng), 0.0f, u(rng)}, i % 3, 3);
    o.yaw_deg = u(rng) * 3.0f;
    objs.push_back(o);
  }
  std::uint64_t bakes = 0, late_fallbacks = 0;
  for (int f = 0; f < 300; ++f) {
    const float t = static_cast<float>(f) * 0.02f;
    const glm::vec3 eye(30.0f * std::cos(t), 2.0f, 30.0f * std::sin(t));
    const glm::vec3 fwd(std::cos(t * 3.0f), 0.0f, std::sin(t * 3.0f));
    const FramePlan& p = planner.plan(input(camera_at(eye, fwd), objs, 5.0f, 33.3 * f), dev);
    ASSERT_TRUE(finite_plan(p));
    ASSERT_LE(planner.cache().used_bytes(), planner.cache().budget_bytes());
    ASSERT_EQ(dev.live.size(), planner.cache().size());
    for (const DrawItem& d : p.draws) {
      if (d.current.kind == Kind::impostor) {
        ASSERT_TRUE(planner.cache().valid(d.current.entry));
      }
      if (d.previous.kind == Kind::impostor) {
        ASSERT_TRUE(planner.cache().valid(d.previous.entry));
      }
      ASSERT_GE(d.blend, 0.0f);
      ASSERT_LE(d.blend, 1.0f);
    }
    bakes += p.bakes.size();
    if (f >= 200) late_fallbacks += p.fallbacks;
  }
  EXPECT_EQ(dev.bad_releases, 0u);
  EXPECT_EQ(dev.bad_bakes, 0u);
  EXPECT_GT(bakes, 50u);
  // Not wedged: with 512 x 512 impostors allowed, a cache this small could fill with a few, each
  // the best fit of some tree in view, so nothing could be evicted and up to 38 trees a frame
  // were drawn true for want of one to the end (8 of 12 seeds). min_largest keeps the classes
  // small enough: 0.1-0.5 a frame over those seeds.
  EXPECT_LT(late_fallbacks, 100u);
  EXPECT_GT(planner.cache().stats().evictions, 0u);  // the small cache really was under pressure
}

// The cross-fade tests: one tree at (0, 0, -50), 250 ms fades, a 50 ms budget; seen from 3 m
// it is critical (true at LOD 0), from the origin an impostor, and orbiting 15 degrees round it
// needs a new bake (q drops to (0.25 + 0.5*3)/2.5 = 0.7).
struct FadeRig {
  RecordingDevice dev;
  Planner planner{[] {
    Config c = quiet_config();
    c.transition_ms = 250.0f;
    return c;
  }()};
  std::vector<VisibleObject> objs = {tree(0, {0, 0, -50})};
  const FramePlan& plan(const Camera& cam, double t) {
    return planner.plan(input(cam, objs, 50.0f, t), dev);
  }
  static Camera near() { return camera_at({0, 0, -47}); }
  static Camera far() { return camera_at({0, 0, 0}); }
  static Camera orbit() {
    const float a = glm::radians(15.0f);
    const glm::vec3 eye(50.0f * std::sin(a), 0.0f, -50.0f + 50.0f * std::cos(a));
    return camera_at(eye, glm::vec3(0, 0, -50) - eye);
  }
};

TEST(ImpostorPlanner, TransitionsRampOverTheConfiguredTime) {
  FadeRig r;
  // t = 0: true geometry, nothing to fade from yet.
  const FramePlan& p0 = r.plan(FadeRig::near(), 0.0);
  EXPECT_EQ(p0.draws[0].current.kind, Kind::true_geometry);
  EXPECT_EQ(p0.draws[0].previous.kind, Kind::none);
  // t = 50: impostor baked; the fade from true (LOD 0) started at the previous frame (t = 0),
  // so this first frame of it already shows the impostor at 50/250 = 0.2.
  const FramePlan& p1 = r.plan(FadeRig::far(), 50.0);
  EXPECT_EQ(p1.draws[0].current.kind, Kind::impostor);
  EXPECT_EQ(p1.draws[0].previous.kind, Kind::true_geometry);
  EXPECT_NEAR(p1.draws[0].blend, 0.2f, 1e-6f);
  // t = 175: 175/250 = 0.7.
  const FramePlan& p2 = r.plan(FadeRig::far(), 175.0);
  EXPECT_NEAR(p2.draws[0].blend, 0.7f, 1e-6f);
  EXPECT_EQ(p2.draws[0].previous.kind, Kind::true_geometry);
  // t = 300: done, no previous.
  const FramePlan& p3 = r.plan(FadeRig::far(), 300.0);
  EXPECT_FLOAT_EQ(p3.draws[0].blend, 1.0f);
  EXPECT_EQ(p3.draws[0].previous.kind, Kind::none);
  const EntryId old_entry = p3.draws[0].current.entry;
  // Orbit: a new impostor, and the old one fades out (kept alive while it does).
  const FramePlan& p4 = r.plan(FadeRig::orbit(), 350.0);
  ASSERT_EQ(p4.bakes.size(), 1u);
  EXPECT_EQ(p4.bakes[0].replaces, old_entry);
  EXPECT_EQ(p4.draws[0].previous.kind, Kind::impostor);
  EXPECT_EQ(p4.draws[0].previous.entry, old_entry);
  EXPECT_NEAR(p4.draws[0].blend, 0.2f, 1e-6f);  // (350 - 300) / 250
  const FramePlan& p5 = r.plan(FadeRig::orbit(), 462.5);
  EXPECT_NEAR(p5.draws[0].blend, 0.65f, 1e-6f);  // 162.5 / 250
  EXPECT_TRUE(r.planner.cache().valid(old_entry));
}

// After a pause (a still camera draws no frames) a switch starts at most one budget back, not
// at the last frame: that would be a hard swap.
TEST(ImpostorPlanner, SwitchAfterAPauseFadesFromOneBudgetBack) {
  FadeRig r;
  r.plan(FadeRig::near(), 0.0);
  const FramePlan& p = r.plan(FadeRig::far(), 5000.0);
  EXPECT_EQ(p.draws[0].current.kind, Kind::impostor);
  EXPECT_EQ(p.draws[0].previous.kind, Kind::true_geometry);
  EXPECT_NEAR(p.draws[0].blend, 0.2f, 1e-6f);  // 50 / 250
}

// Going back to what an object is fading from continues from where the fade stands: no jump to
// the other side and no full fade again (each frame of one draws both).
TEST(ImpostorPlanner, TransitionsReverseFromWhereTheyStand) {
  FadeRig r;
  r.plan(FadeRig::near(), 0.0);
  r.plan(FadeRig::far(), 50.0);
  const FramePlan& p1 = r.plan(FadeRig::far(), 150.0);
  ASSERT_EQ(p1.draws[0].current.kind, Kind::impostor);
  ASSERT_NEAR(p1.draws[0].blend, 0.6f, 1e-6f);  // true geometry still at 0.4
  const EntryId entry = p1.draws[0].current.entry;
  // t = 200: back near. The true tree stood at 0.4 at t = 150; 50 ms later it is at 0.6, the
  // impostor at 0.4 (a restart would show true at 0.2 and fade for another 200 ms).
  const FramePlan& p2 = r.plan(FadeRig::near(), 200.0);
  EXPECT_EQ(p2.draws[0].current.kind, Kind::true_geometry);
  EXPECT_EQ(p2.draws[0].previous.kind, Kind::impostor);
  EXPECT_EQ(p2.draws[0].previous.entry, entry);
  EXPECT_NEAR(p2.draws[0].blend, 0.6f, 1e-6f);
  EXPECT_NEAR(r.plan(FadeRig::near(), 250.0).draws[0].blend, 0.8f, 1e-6f);
  // t = 300: the true tree at 1, done: 100 ms back after 150 ms out.
  const FramePlan& p3 = r.plan(FadeRig::near(), 300.0);
  EXPECT_FLOAT_EQ(p3.draws[0].blend, 1.0f);
  EXPECT_EQ(p3.draws[0].previous.kind, Kind::none);
}

// A switch to a third representation mid-fade fades from the one the object was fading to.
TEST(ImpostorPlanner, ThirdRepresentationFadesFromTheOneFadingIn) {
  FadeRig r;
  r.plan(FadeRig::near(), 0.0);
  const FramePlan& p1 = r.plan(FadeRig::far(), 50.0);
  ASSERT_EQ(p1.draws[0].current.kind, Kind::impostor);  // fading in from t = 0: 0.2
  const EntryId first = p1.draws[0].current.entry;
  const FramePlan& p = r.plan(FadeRig::orbit(), 100.0);
  ASSERT_EQ(p.bakes.size(), 1u);
  ASSERT_EQ(p.draws[0].current.kind, Kind::impostor);
  ASSERT_NE(p.draws[0].current.entry, first);
  // From the first impostor (kept valid while it fades), from the previous frame: 50 / 250.
  EXPECT_EQ(p.draws[0].previous.kind, Kind::impostor);
  EXPECT_EQ(p.draws[0].previous.entry, first);
  EXPECT_TRUE(r.planner.cache().valid(first));
  EXPECT_NEAR(p.draws[0].blend, 0.2f, 1e-6f);
}

TEST(ImpostorPlanner, InstancesShareImpostorsInModelSpace) {
  RecordingDevice dev;
  Planner planner(quiet_config());
  // Tree 0 (yaw 0) at (0,0,-50) sees the viewer along world +Z = model +Z. Tree 1 (yaw 90) at
  // (-50,0,0) sees it along world +X; rotating by -90 degrees gives model +Z too.
  std::vector<VisibleObject> objs = {tree(0, {0, 0, -50}), tree(1, {-50, 0, 0})};
  objs[1].yaw_deg = 90.0f;
  Camera cam = camera_at({0, 0, 0}, {-1, 0, -1});
  cam.vfov_deg = 90.0f;
  const FramePlan& p = planner.plan(input(cam, objs, 16.0f), dev);
  ASSERT_EQ(p.bakes.size(), 1u);
  ASSERT_EQ(p.draws[0].current.kind, Kind::impostor);
  ASSERT_EQ(p.draws[1].current.kind, Kind::impostor);
  EXPECT_EQ(p.draws[0].current.entry, p.draws[1].current.entry);
  EXPECT_NEAR(glm::dot(p.draws[1].view_dir_model, glm::vec3(0, 0, 1)), 1.0f, 1e-5f);
}

TEST(ImpostorPlanner, ThresholdBaseline) {
  Config c = quiet_config();
  c.planner = PlannerKind::threshold;  // threshold_error 0.25
  RecordingDevice dev;
  Planner planner(c);
  std::vector<VisibleObject> objs;
  for (std::uint32_t i = 0; i < 4; ++i)
    objs.push_back(tree(i, {0, 0, 0}, i));  // 4 models, one spot
  const auto orbit = [](float deg) {
    const float a = glm::radians(deg);
    const glm::vec3 eye(50.0f * std::sin(a), 0.0f, 50.0f * std::cos(a));
    return camera_at(eye, -eye);
  };
  // No budget at all, yet every object without an impostor gets one.
  EXPECT_EQ(planner.plan(input(orbit(0), objs, 0.0f), dev).bakes.size(), 4u);
  EXPECT_EQ(planner.plan(input(orbit(0), objs, 0.0f, 16.0), dev).bakes.size(), 0u);
  // Weights 1, 0.5, 1, 0.5 (dir, persp, lod, res; sum 3), the other aspects 1.
  // 5 degrees: dir 1 - 5/20 = 0.75, q = (0.75 + 0.5 + 1 + 0.5)/3 = 0.917, error 0.083 < 0.25.
  EXPECT_EQ(planner.plan(input(orbit(5), objs, 0.0f, 32.0), dev).bakes.size(), 0u);
  // 17 degrees: dir 0.15, q = 2.15/3 = 0.717, error 0.283 > 0.25: all four re-rendered.
  EXPECT_EQ(planner.plan(input(orbit(17), objs, 0.0f, 48.0), dev).bakes.size(), 4u);
}

TEST(ImpostorPlanner, RoundRobinBaseline) {
  Config c = quiet_config();
  c.planner = PlannerKind::roundrobin;  // 2 per frame
  RecordingDevice dev;
  Planner planner(c);
  std::vector<VisibleObject> objs;
  for (std::uint32_t i = 0; i < 5; ++i) objs.push_back(tree(i, {0, 0, -50}, i));
  const std::vector<std::vector<std::uint32_t>> expected = {{0, 1}, {2, 3}, {4, 0}, {1, 2}};
  for (std::size_t f = 0; f < expected.size(); ++f) {
    const FramePlan& p = planner.plan(
        input(camera_at({0, 0, 0}), objs, 1000.0f, 16.0 * static_cast<double>(f)), dev);
    ASSERT_EQ(p.bakes.size(), 2u) << "frame " << f;
    EXPECT_EQ(p.bakes[0].request.object, expected[f][0]);
    EXPECT_EQ(p.bakes[1].request.object, expected[f][1]);
  }
}

TEST(ImpostorPlanner, ExtremeCamerasAndDistances) {
  RecordingDevice dev;
  Planner planner;
  std::vector<VisibleObject> objs = {tree(0, {0, 0, -1e-6f}), tree(1, {0, 0, -1e7f}),
                                     tree(2, {0, 0, -30})};
  objs[0].radius = 1e-6f;
  objs[0].height = 1e-6f;
  int f = 0;
  for (float fov : {1.0f, 179.0f, 60.0f}) {
    Camera cam = camera_at({0, 0, 0});
    cam.vfov_deg = fov;
    for (int i = 0; i < 3; ++i) {
      const FramePlan& p = planner.plan(input(cam, objs, 16.0f, 16.0 * f++), dev);
      ASSERT_TRUE(finite_plan(p)) << fov;
      EXPECT_TRUE(p.draws[0].critical);  // camera within 1.25*c of a 1e-6 m tree
    }
  }
  // Garbage input does not leak NaN either.
  objs.push_back(tree(3, {NAN, 0, 0}));
  Camera cam = camera_at({0, 0, 0});
  cam.forward = {0, 0, 0};
  cam.vfov_deg = NAN;
  EXPECT_TRUE(finite_plan(planner.plan(input(cam, objs, NAN, 1000.0), dev)));
}

TEST(ImpostorPlanner, ZeroSizeCacheDrawsEverythingTrue) {
  Config c = quiet_config();
  c.cache_mb = -1.0f;
  RecordingDevice dev;
  Planner planner(c);
  const auto objs = row_of_ten();
  const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 16.0f), dev);
  EXPECT_EQ(p.impostors, 0u);
  EXPECT_EQ(p.true_draws, 10u);
  EXPECT_TRUE(p.bakes.empty());
  EXPECT_GE(p.failed_bakes, 1u);
  EXPECT_TRUE(dev.calls.empty());
}

TEST(ImpostorPlanner, OverheadIsMeasuredAndCharged) {
  RecordingDevice dev;
  Planner planner;  // overhead charged (default)
  const auto objs = row_of_ten();
  planner.plan(input(camera_at({0, 0, 0}), objs, 16.0f), dev);
  const FramePlan& p = planner.plan(input(camera_at({0, 0, 0}), objs, 16.0f, 16.0), dev);
  EXPECT_GT(p.overhead_ms, 0.0f);
  EXPECT_GT(p.charged_overhead_ms, 0.0f);
  EXPECT_NEAR(p.planned_ms, p.charged_overhead_ms + p.est_draw_ms + p.est_bake_ms, 1e-4f);
}

// n trees of `models` models and 3 LODs, `columns` to a row `spacing` m apart, centred on the
// origin, each turned its own way.
std::vector<VisibleObject> grid_forest(std::uint32_t n, std::uint32_t columns, float spacing,
                                       std::uint32_t models) {
  std::vector<VisibleObject> objs;
  const float half_x = 0.5f * spacing * static_cast<float>(columns - 1);
  const float half_z = 0.5f * spacing * static_cast<float>((n - 1) / columns);
  for (std::uint32_t i = 0; i < n; ++i) {
    const float x = static_cast<float>(i % columns) * spacing - half_x;
    const float z = static_cast<float>(i / columns) * spacing - half_z;
    VisibleObject o = tree(i, {x, 0.0f, z}, i % models, 3);
    o.yaw_deg = static_cast<float>(i * 37 % 360);
    objs.push_back(o);
  }
  return objs;
}

TEST(ImpostorPlanner, HundredThousandInstances) {
  RecordingDevice dev;
  dev.keep_calls = false;
  Planner planner;
  const std::vector<VisibleObject> objs = grid_forest(100000, 317, 5.0f, 4);
  for (int f = 0; f < 3; ++f) {
    const Camera cam = camera_at({0.5f * static_cast<float>(f), 3.0f, 0.0f});
    const FramePlan& p = planner.plan(input(cam, objs, 33.0f, 33.0 * f), dev);
    ASSERT_EQ(p.draws.size(), objs.size());
    ASSERT_TRUE(finite_plan(p));
    EXPECT_GE(p.bakes.size(), 1u);
    EXPECT_LE(p.bakes.size(), 64u);
  }
}

// planner_threads = 2 splits the analysis of a large frame with a helper thread: the plans are
// the same, item for item and bit for bit, as with one thread, frame after frame.
TEST(ImpostorPlanner, TheHelperThreadPlansExactlyAsOneThread) {
  std::vector<VisibleObject> objs = grid_forest(20000, 149, 4.0f, 5);
  std::vector<std::unique_ptr<RecordingDevice>> devs;
  std::vector<std::unique_ptr<Planner>> planners;
  for (int threads : {1, 2}) {
    Config c = quiet_config();  // no overhead charge: the budget does not depend on timing
    c.planner_threads = threads;
    planners.push_back(std::make_unique<Planner>(c));
    devs.push_back(std::make_unique<RecordingDevice>());
    devs.back()->keep_calls = false;
  }
  for (int f = 0; f < 8; ++f) {
    const float t = static_cast<float>(f);
    const Camera cam =
        camera_at({3.0f * t, 4.0f, 10.0f - 2.0f * t},
                  glm::normalize(glm::vec3(std::sin(0.2f * t), -0.05f, -std::cos(0.2f * t))));
    if (f == 5) objs[7].yaw_deg += 90.0f;  // a changed rotation goes through the yaw cache
    const FramePlan& a = planners[0]->plan(input(cam, objs, 33.0f, 33.0 * f), *devs[0]);
    const FramePlan& b = planners[1]->plan(input(cam, objs, 33.0f, 33.0 * f), *devs[1]);
    ASSERT_EQ(a.draws.size(), b.draws.size());
    for (std::size_t i = 0; i < a.draws.size(); ++i) {
      const DrawItem& x = a.draws[i];
      const DrawItem& y = b.draws[i];
      ASSERT_TRUE(x.object == y.object && x.current == y.current && x.previous == y.previous &&
                  x.blend == y.blend && x.quality == y.quality && x.importance == y.importance &&
                  x.critical == y.critical && x.fallback == y.fallback &&
                  x.view_dir_model == y.view_dir_model)
          << "frame " << f << ", draw " << i;
    }
    ASSERT_EQ(a.bakes.size(), b.bakes.size()) << "frame " << f;
    for (std::size_t i = 0; i < a.bakes.size(); ++i) {
      EXPECT_EQ(a.bakes[i].request.object, b.bakes[i].request.object);
      EXPECT_EQ(a.bakes[i].request.lod, b.bakes[i].request.lod);
      EXPECT_EQ(a.bakes[i].request.dir_model, b.bakes[i].request.dir_model);
      EXPECT_EQ(a.bakes[i].benefit, b.bakes[i].benefit);
    }
    EXPECT_EQ(a.scene_quality, b.scene_quality);
    EXPECT_EQ(a.planned_ms, b.planned_ms);
    EXPECT_GE(a.bakes.size(), 1u);
  }
  const CacheStats sa = planners[0]->cache().stats(), sb = planners[1]->cache().stats();
  EXPECT_EQ(sa.hits, sb.hits);
  EXPECT_EQ(sa.misses, sb.misses);
  EXPECT_EQ(sa.examined, sb.examined);
  EXPECT_GT(sa.hits, 0u) << "the frames after the first find impostors";
}

}  // namespace
}  // namespace canopy::impostor

namespace canopy::impostor {
namespace {

TEST(ImpostorPlanner, PlannersSharingACacheReuseEachOthersImpostors) {
  // Viewer A bakes an impostor of a far tree; viewer B, looking at the same tree from nearly
  // the same direction and with no time to bake (zero budget, no forced bakes), draws A's
  // impostor instead of drawing the tree true.
  Config c = quiet_config();
  Cache shared(c.resolved());
  RecordingDevice dev;
  Config starved = c;
  starved.min_bakes_per_frame = -1;
  starved.min_bake_fraction = -1.0f;
  Planner a(c, shared), b(starved, shared);
  const std::vector<VisibleObject> objs = {tree(0, {0, 0, -60})};
  const FramePlan& pa = a.plan(input(camera_at({0, 0, 0}), objs, 20.0f), dev);
  ASSERT_EQ(pa.bakes.size(), 1u);
  EXPECT_EQ(shared.size(), 1u);
  const FramePlan& pb = b.plan(input(camera_at({0.5f, 0, 0}), objs, 0.0f), dev);
  EXPECT_TRUE(pb.bakes.empty());
  EXPECT_EQ(pb.draws[0].current.kind, Kind::impostor);
  EXPECT_EQ(pb.draws[0].current.entry, pa.draws[0].current.entry);
  EXPECT_EQ(shared.size(), 1u) << "no second impostor for the same view";
  EXPECT_EQ(&a.cache(), &b.cache());
  Planner alone(starved);  // the same viewer with a cache of its own has nothing to draw with
  const FramePlan& pc = alone.plan(input(camera_at({0.5f, 0, 0}), objs, 0.0f), dev);
  EXPECT_EQ(pc.draws[0].current.kind, Kind::true_geometry);
  EXPECT_TRUE(pc.draws[0].fallback);
}

// A device whose bakes take real time, as the GL device's do on a software rasteriser.
class SlowBakeDevice final : public Device {
 public:
  SlotHandle allocate(const SlotSpec& spec) override { return inner.allocate(spec); }
  void release(SlotHandle slot) override { inner.release(slot); }
  void bake(const BakeRequest& request, SlotHandle slot) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    inner.bake(request, slot);
  }
  RecordingDevice inner;
};

TEST(ImpostorPlanner, TheDevicesTimeIsNotChargedAsPlanningOverhead) {
  // Bakes cost their learned phi in the plan; charging their time again as the planner's own
  // overhead counted them twice and left a loose budget unspent (frames 10 % early).
  Config c = quiet_config();
  c.ignore_overhead = false;
  SlowBakeDevice dev;
  Planner planner(c);
  const auto objs = row_of_ten();
  const FramePlan& p1 = planner.plan(input(camera_at({0, 0, 0}), objs, 100.0f), dev);
  ASSERT_GE(p1.bakes.size(), 5u);  // at least 100 ms in the device
  EXPECT_LT(p1.overhead_ms, 20.0f);
  const FramePlan& p2 = planner.plan(input(camera_at({0, 0, 0}), objs, 100.0f, 16.0), dev);
  EXPECT_LT(p2.charged_overhead_ms, 20.0f);
}

// Ten trees of ten models with three LODs (true: 2, 1 and 0.5 ms), none cached, planned once
// with `c` and `budget_ms`: trees without an impostor are drawn true at LOD 2 (5 ms in all).
struct SpareCase {
  std::unique_ptr<Planner> planner;
  FramePlan plan;
};

SpareCase plan_ten_trees(const Config& c, float budget_ms) {
  SpareCase out{std::make_unique<Planner>(c), {}};
  std::vector<VisibleObject> objs;
  for (std::uint32_t i = 0; i < 10; ++i) {
    objs.push_back(tree(i, {-20.0f + 4.0f * static_cast<float>(i), 0.0f, -50.0f}, i, 3));
    out.planner->cost().observe_true(i, 0, 2.0f);
    out.planner->cost().observe_true(i, 1, 1.0f);
    out.planner->cost().observe_true(i, 2, 0.5f);
  }
  RecordingDevice dev;
  out.plan = out.planner->plan(input(camera_at({0, 0, 0}), objs, budget_ms), dev);
  return out;
}

// At most one bake a frame, costing 1 - 0.498 ms net: a budget of 5.502 + `spare` leaves
// `spare` unspent.
SpareCase plan_with_spare(float spare, float fraction = 0.0f) {
  Config c = quiet_config();
  c.max_bakes_per_frame = 1;
  c.initial_bake_ms = 1.0f;
  c.spare_true_fraction = fraction;
  return plan_ten_trees(c, 5.502f + spare);
}

// One bake, the other nine trees at their fallback, and `left` ms carried to the next frame.
void expect_all_left_carried(const FramePlan& p, float left) {
  EXPECT_EQ(p.bakes.size(), 1u);
  EXPECT_EQ(p.spare_true, 0u);
  EXPECT_EQ(p.fallbacks, 9u);
  EXPECT_NEAR(p.carry_out_ms, left, 1e-3f);
}

TEST(ImpostorPlanner, SpareTimeDrawsTheTreesThatGainMostTrue) {
  const SpareCase off = plan_with_spare(2.2f, -1.0f);
  expect_all_left_carried(off.plan, 2.2f);

  // 2.2 ms: a few trees one or two LODs finer, the most important first, within the budget.
  const SpareCase some = plan_with_spare(2.2f);
  ASSERT_EQ(some.plan.bakes.size(), 1u);
  EXPECT_GE(some.plan.spare_true, 2u);
  EXPECT_LE(some.plan.spare_true, 4u);  // the cheapest step is 0.5 ms
  EXPECT_LE(some.plan.planned_ms, some.plan.budget_ms + 1e-4f);
  EXPECT_GT(some.plan.scene_quality, off.plan.scene_quality);
  float least_promoted = 1.0f, most_left = 0.0f;
  for (const DrawItem& d : some.plan.draws) {
    if (d.current.kind != Kind::true_geometry) continue;
    if (d.fallback) {
      EXPECT_EQ(d.current.lod, 2);
      most_left = std::max(most_left, d.importance);
    } else {
      EXPECT_LT(d.current.lod, 2);
      least_promoted = std::min(least_promoted, d.importance);
    }
  }
  EXPECT_GT(least_promoted, most_left);

  // Plenty of time: every tree that was not baked is drawn true at LOD 0.
  const SpareCase all = plan_with_spare(50.0f);
  EXPECT_EQ(all.plan.spare_true, 9u);
  EXPECT_EQ(all.plan.fallbacks, 0u);
  for (const DrawItem& d : all.plan.draws) {
    if (d.current.kind == Kind::true_geometry) {
      EXPECT_EQ(d.current.lod, 0);
    }
  }
  EXPECT_LE(all.plan.planned_ms, all.plan.budget_ms + 1e-4f);
}

// Bakes cost 3 ms (2.502 net) and up to 64 fit a frame: a budget of 9.002 ms takes one bake
// and stops at the second, with 1.5 ms left.
SpareCase plan_blocked(float carry_max_fraction) {
  Config c = quiet_config();
  c.initial_bake_ms = 3.0f;
  c.carry_max_fraction = carry_max_fraction;
  return plan_ten_trees(c, 9.002f);
}

TEST(ImpostorPlanner, TimeLeftBeforeABakeThatDoesNotFitIsCarriedNotDrawnTrue) {
  // The default carry bound (half the budget, 4.5 ms) keeps all 1.5 ms for the next frame,
  // where the second bake fits; drawing trees true with it would cost that bake.
  const SpareCase kept = plan_blocked(0.0f);
  expect_all_left_carried(kept.plan, 1.5f);

  // A bound of 0.05 x 9.002 = 0.45 ms would lose 1.05 ms: that part is spare, enough for
  // two 0.5 ms steps from LOD 2 to LOD 1; the carry keeps the rest.
  const SpareCase spent = plan_blocked(0.05f);
  ASSERT_EQ(spent.plan.bakes.size(), 1u);
  EXPECT_EQ(spent.plan.spare_true, 2u);
  EXPECT_NEAR(spent.plan.carry_out_ms, 0.45f, 1e-3f);
  EXPECT_GT(spent.plan.scene_quality, kept.plan.scene_quality);
}

TEST(ImpostorPlanner, TimeLeftBeforeABakeNotWorthForcingIsCarriedNotDrawnTrue) {
  // Ten trees baked in frame 1; the camera then steps 3 m aside, and 1.5 ms is left after the
  // quads. Every re-bake (3 ms) would be forced past the budget, and none gains
  // forced_min_gain, so nothing is baked. The bakes still want the time: it waits for the
  // next frame, where one fits, rather than drawing a tree true (1 ms) now.
  Config c = quiet_config();
  c.initial_bake_ms = 3.0f;
  c.carry_max_fraction = 1.0f;  // the quads are cheap: half this budget would not hold 1.5 ms
  RecordingDevice dev;
  Planner planner(c);
  const auto objs = row_of_ten();
  ASSERT_EQ(planner.plan(input(camera_at({0, 0, 0}), objs, 100.0f), dev).bakes.size(), 10u);
  FrameInput next =
      input(camera_at({3, 0, 0}), objs, 10.0f * planner.cost().quad_ms() + 1.5f, 16.0);
  next.last_frame_ms = 100.0f;  // frame 1 took all its budget: nothing carried in
  const FramePlan& p = planner.plan(next, dev);
  EXPECT_TRUE(p.bakes.empty());
  EXPECT_EQ(p.spare_true, 0u);
  EXPECT_EQ(p.impostors, 10u);
  EXPECT_LT(p.scene_quality, 1.0f);  // a bake had something to gain
  EXPECT_NEAR(p.carry_out_ms, 1.5f, 1e-3f);
}

// A tree 1.5 c ahead (c = 4.47; near, not critical: critical_threshold 1 leaves the distance
// alone to decide) and a far one, both of a model with three LODs (true: 2, 1 and 0.5 ms),
// neither cached: drawing the near one true at LOD 0 adds 1.5 ms to its fallback's 0.5.
struct NearCase {
  std::unique_ptr<Planner> planner;
  std::vector<VisibleObject> objs;
  RecordingDevice dev;
};
NearCase near_case(float near_true_factor, PlannerKind planner = PlannerKind::gremm) {
  Config c = quiet_config();
  c.critical_threshold = 1.0f;
  c.near_true_factor = near_true_factor;
  c.planner = planner;
  NearCase out{std::make_unique<Planner>(c),
               {tree(0, {0.0f, 0.0f, -6.7f}, 0, 3), tree(1, {3.0f, 0.0f, -60.0f}, 0, 3)},
               {}};
  out.planner->cost().observe_true(0, 0, 2.0f);
  out.planner->cost().observe_true(0, 1, 1.0f);
  out.planner->cost().observe_true(0, 2, 0.5f);
  return out;
}

bool drawn_true_lod0(const FramePlan& p, std::size_t i) {
  return p.draws[i].critical && p.draws[i].current.kind == Kind::true_geometry &&
         p.draws[i].current.lod == 0;
}

TEST(ImpostorPlanner, NearTreesAreDrawnTrueWhileTheFrameAffordsThem) {
  {  // a loose budget: the near tree true at LOD 0, counted in the draws; the far one not
    NearCase k = near_case(0.0f);
    const FramePlan& p = k.planner->plan(input(camera_at({0, 0, 0}), k.objs, 100.0f), k.dev);
    EXPECT_TRUE(drawn_true_lod0(p, 0));
    EXPECT_FALSE(p.draws[1].critical);
    EXPECT_EQ(p.critical, 1u);
    EXPECT_LE(p.planned_ms, p.budget_ms + 1e-4f);
  }
  // Off, and the baselines (their rules have no budget): planned like any other tree.
  for (const auto& [factor, planner] :
       {std::pair{-1.0f, PlannerKind::gremm}, std::pair{0.0f, PlannerKind::threshold},
        std::pair{0.0f, PlannerKind::roundrobin}}) {
    NearCase k = near_case(factor, planner);
    const FramePlan& p = k.planner->plan(input(camera_at({0, 0, 0}), k.objs, 100.0f), k.dev);
    EXPECT_FALSE(p.draws[0].critical);
    EXPECT_EQ(p.critical, 0u);
  }
  {  // 3 ms: 2 free after the two fallbacks, less the bake floor (0.75) and the margin (0.15)
     // leaves 1.1, short of the 1.5 it adds: not true
    NearCase k = near_case(0.0f);
    const FramePlan& p = k.planner->plan(input(camera_at({0, 0, 0}), k.objs, 3.0f), k.dev);
    EXPECT_FALSE(p.draws[0].critical);
  }
  {  // ... but drawn true last frame, it keeps its place while the 1.5 ms fit at all. (Frame 1
     // baked the far tree: its quad leaves 2.5 - 0.5 - quad = 2.0 free, 1.25 without the floor
     // and the margin.)
    NearCase k = near_case(0.0f);
    ASSERT_TRUE(
        drawn_true_lod0(k.planner->plan(input(camera_at({0, 0, 0}), k.objs, 100.0f), k.dev), 0));
    FrameInput next = input(camera_at({0, 0, 0}), k.objs, 2.5f, 16.0);
    next.last_frame_ms = 100.0f;  // nothing carried in
    const FramePlan& kept = k.planner->plan(next, k.dev);
    EXPECT_EQ(kept.draws[1].current.kind, Kind::impostor);
    EXPECT_TRUE(drawn_true_lod0(kept, 0));
    FrameInput tight = input(camera_at({0, 0, 0}), k.objs, 1.9f, 32.0);
    tight.last_frame_ms = 2.5f;
    EXPECT_FALSE(k.planner->plan(tight, k.dev).draws[0].critical);  // 1.4 free: not even so
  }
}

// A tree (radius 2, height 8: c = 4.47) 50 m ahead, first seen in frame 3 of a camera moving
// along +x at 10 m/s (0.5 m per 50 ms frame: x = -1, -0.5, 0 at t = 0, 50, 100); `xs` moves the
// three positions, `objs` and `forward` change the scene and the view. Returns frame 3's plan,
// and keeps the planner for a frame 4.
struct LeadCase {
  RecordingDevice dev;
  std::unique_ptr<Planner> planner;
  std::vector<VisibleObject> objs;
  const FramePlan* p3 = nullptr;
};
std::unique_ptr<LeadCase> lead_case(Config c, std::array<float, 3> xs = {-1.0f, -0.5f, 0.0f},
                                    std::vector<VisibleObject> objs = {tree(0, {0, 0, -50})},
                                    glm::vec3 forward = {0, 0, -1}) {
  auto k = std::make_unique<LeadCase>();
  k->planner = std::make_unique<Planner>(c);
  k->objs = std::move(objs);
  const std::vector<VisibleObject> none;
  k->planner->plan(input(camera_at({xs[0], 0, 0}, forward), none, 50.0f, 0.0), k->dev);
  k->planner->plan(input(camera_at({xs[1], 0, 0}, forward), none, 50.0f, 50.0), k->dev);
  k->p3 =
      &k->planner->plan(input(camera_at({xs[2], 0, 0}, forward), k->objs, 50.0f, 100.0), k->dev);
  return k;
}

TEST(ImpostorPlanner, BakesLeadASteadilyMovingCamera) {
  // Defaults: the lead is at most 500 ms (5 m) and may start the impostor at 0.95. Aspects,
  // from the camera: direction 1 - angle/20 degrees, weight 1 of 3 (LOD and resolution are 1,
  // the perspective changes by 0.0004 at most here). 5 m ahead is 5.71 degrees off, a loss of
  // 0.095: the lead is scaled by 0.05/0.095 to 2.62 m, 3.0 degrees, 0.050.
  Config c = quiet_config();
  c.spare_true_fraction = -1.0f;  // (the budget would draw it true in frame 4)
  std::unique_ptr<LeadCase> k = lead_case(c);
  const FramePlan& p = *k->p3;
  EXPECT_TRUE(p.leading);
  ASSERT_EQ(p.bakes.size(), 1u);
  const BakeRequest& r = p.bakes[0].request;
  EXPECT_NEAR(r.eye_world.x, 2.62f, 0.03f);
  EXPECT_FLOAT_EQ(r.eye_world.y, 0.0f);
  EXPECT_FLOAT_EQ(r.eye_world.z, 0.0f);
  EXPECT_NEAR(r.distance, glm::length(r.eye_world - glm::vec3(0, 0, -50)), 1e-3f);
  EXPECT_NEAR(p.draws[0].quality, 0.95f, 0.003f);
  // Frame 4, 0.5 m on: nearer the point it was rendered from, so better (2.4 degrees off),
  // and not re-baked (a new lead bake would start no better).
  const FramePlan& p4 =
      k->planner->plan(input(camera_at({0.5f, 0, 0}), k->objs, 50.0f, 150.0), k->dev);
  EXPECT_TRUE(p4.bakes.empty());
  EXPECT_NEAR(p4.draws[0].quality, 1.0f - 2.42f / 20.0f / 3.0f, 0.003f);
  // With 2 degrees tolerated, 5 m ahead is unusable (quality 0): the lead is scaled by 0.05 to
  // 0.25 m, 0.29 degrees, a loss of 0.048.
  c.k_dir_deg = 2.0f;
  std::unique_ptr<LeadCase> narrow = lead_case(c);
  ASSERT_EQ(narrow->p3->bakes.size(), 1u);
  EXPECT_NEAR(narrow->p3->bakes[0].request.eye_world.x, 0.25f, 0.005f);
  EXPECT_NEAR(narrow->p3->draws[0].quality, 1.0f - 0.286f / 2.0f / 3.0f, 0.003f);
}

TEST(ImpostorPlanner, ALeadTowardsATreeStopsShortOfIt) {
  // A tree 3 m tall of radius 1 (c = 1.80) 6 m ahead on the path: neither critical nor near
  // (1.6 c = 2.88). Only the perspective aspect changes, weight 0.5 of 3, 0 once its error
  // reaches 1 m. 5 m on would be within the critical distance (1.25 c = 2.25): halved, 2.5 m;
  // there the perspective is lost (0.167); scaled by 0.05/0.167, 0.75 m, a loss of 0.028.
  Config c = quiet_config();
  c.spare_true_fraction = -1.0f;
  std::vector<VisibleObject> ahead{tree(0, {6.0f, 0.0f, 0.0f})};
  ahead[0].radius = 1.0f;
  ahead[0].height = 3.0f;
  const std::unique_ptr<LeadCase> k = lead_case(c, {-1.0f, -0.5f, 0.0f}, ahead, {1, 0, 0});
  const FramePlan& p = *k->p3;
  EXPECT_FALSE(p.draws[0].critical);
  ASSERT_EQ(p.bakes.size(), 1u);
  EXPECT_NEAR(p.bakes[0].request.eye_world.x, 0.75f, 0.005f);
  EXPECT_NEAR(p.draws[0].quality, 0.972f, 0.002f);
}

TEST(ImpostorPlanner, NoLeadWithoutSteadyMotionNorForTheBaselines) {
  const auto eye_of = [](const LeadCase& k) {
    EXPECT_EQ(k.p3->bakes.size(), 1u);
    return k.p3->bakes.empty() ? glm::vec3(99.0f) : k.p3->bakes[0].request.eye_world;
  };
  const glm::vec3 camera(0.0f);
  const auto unled_eye = [&](const LeadCase& k) {
    EXPECT_FALSE(k.p3->leading);
    return eye_of(k);
  };
  // A jump (5.5 m in a frame after 0.5 m: no steady velocity), still camera, lead off.
  EXPECT_EQ(unled_eye(*lead_case(quiet_config(), {-1.0f, -0.5f, 5.0f})), glm::vec3(5.0f, 0, 0));
  EXPECT_EQ(unled_eye(*lead_case(quiet_config(), {-1.0f, -0.5f, -0.5f})), glm::vec3(-0.5f, 0, 0));
  Config off = quiet_config();
  off.lead_max_ms = -1.0f;
  EXPECT_EQ(unled_eye(*lead_case(off)), camera);
  // The baselines render from the camera, as published.
  for (PlannerKind kind : {PlannerKind::threshold, PlannerKind::roundrobin}) {
    Config c = quiet_config();
    c.planner = kind;
    EXPECT_EQ(unled_eye(*lead_case(c)), camera);
  }
  // Absurd steady speeds: 1e28 m/ms (no point ahead keeps the impostor usable within the
  // probes; the frame counts as leading, its bake could not) and 1e36 m/ms (the lead
  // overflows: not leading): the camera, and nothing non-finite.
  for (float step : {1e30f, 1e38f}) {
    const std::unique_ptr<LeadCase> k = lead_case(quiet_config(), {-step, -0.5f * step, 0.0f});
    EXPECT_EQ(eye_of(*k), camera);
    EXPECT_EQ(k->p3->leading, step == 1e30f);
    EXPECT_TRUE(finite_plan(*k->p3));
  }
}

TEST(ImpostorPlanner, TheLeadTakesTheVelocityBetweenTheCamerasSamples) {
  // A client's camera moving along +x at 10 m/s (0.01 m/ms), sampled at 0, 29 and 73 ms
  // (x = 0, 0.29, 0.73), is planned for in frames at 0, 33 and 66 ms; the tree of lead_case()
  // is first seen in the third. Between frames the camera seems to speed up from 8.8 to
  // 13.3 m/s (no lead); between its samples it does not.
  Config c = quiet_config();
  c.spare_true_fraction = -1.0f;
  const std::vector<VisibleObject> none;
  const std::array<double, 3> sampled{0.0, 29.0, 73.0}, planned{0.0, 33.0, 66.0};
  const auto at = [](double t_ms) { return camera_at({0.01f * static_cast<float>(t_ms), 0, 0}); };
  for (const bool with_samples : {false, true}) {
    RecordingDevice dev;
    Planner planner(c);
    const std::vector<VisibleObject> objs{tree(0, {0, 0, -50})};
    const FramePlan* p = nullptr;
    for (std::size_t i = 0; i < 3; ++i) {
      FrameInput in = input(at(sampled[i]), i == 2 ? objs : none, 50.0f, planned[i]);
      if (with_samples) in.camera_ms = sampled[i];
      p = &planner.plan(in, dev);
    }
    EXPECT_EQ(p->leading, with_samples);
    ASSERT_EQ(p->bakes.size(), 1u);
    // 5 m ahead scaled to 2.62 m, as in BakesLeadASteadilyMovingCamera.
    EXPECT_NEAR(p->bakes[0].request.eye_world.x, with_samples ? 0.73f + 2.62f : 0.73f, 0.03f);
    if (!with_samples) continue;
    // Frame 4 (100 ms) has no new sample: no lead, and a tree first seen there is baked from
    // the camera. The next sample (110 ms, x = 1.10) is as fast as the last: a lead again.
    const std::vector<VisibleObject> two{objs[0], tree(1, {10, 0, -40})};
    FrameInput same = input(at(73.0), two, 50.0f, 100.0);
    same.camera_ms = 73.0;
    const FramePlan& p4 = planner.plan(same, dev);
    EXPECT_FALSE(p4.leading);
    ASSERT_EQ(p4.bakes.size(), 1u);
    EXPECT_EQ(p4.bakes[0].request.eye_world, at(73.0).position);
    FrameInput next = input(at(110.0), two, 50.0f, 133.0);
    next.camera_ms = 110.0;
    EXPECT_TRUE(planner.plan(next, dev).leading);
  }
}

TEST(ImpostorPlanner, TheSecondaryViewMovesAtTheSamplesVelocity) {
  // The camera of TheLeadTakesTheVelocityBetweenTheCamerasSamples (+x at 0.01 m/ms, sampled at
  // 0, 29 and 73 ms), planned for at 0, 33 and 70 ms with a 33 ms budget, with the secondary
  // view on (ws 0.5, k = 4 frames). In the third frame the thesis's psi is the motion since the
  // last frame, 0.73 - 0.29 = 0.44 m, so the secondary view stands at 0.73 + 4 * 0.44 = 2.49;
  // from the samples it is 0.01 m/ms over a frame's budget, 33 ms (not the last frame's 37),
  // at 0.73 + 4 * 0.33 = 2.05: where the camera is four frames on. A fourth frame with the same
  // sample has no motion: the primary view.
  Config c = quiet_config();
  c.ws = 0.5f;
  c.spare_true_fraction = -1.0f;
  const Config r = c.resolved();
  ASSERT_EQ(r.dead_reckoning_k, 4.0f);
  const std::array<double, 3> sampled{0.0, 29.0, 73.0}, planned{0.0, 33.0, 70.0};
  const auto at = [](double x) { return camera_at({static_cast<float>(x), 0, 0}); };
  // A tree off to the right, so that its centring changes with x.
  const std::vector<VisibleObject> objs{tree(0, {9, 0, -12})};
  const Cylinder cyl{objs[0].centre, objs[0].radius, objs[0].height};
  const auto tau_with_secondary_at = [&](double sec_x) {
    return importance(r, view_importance(r, make_frame(at(0.73)), cyl),
                      view_importance(r, make_frame(at(sec_x)), cyl), 0.0f);
  };
  const float thesis = tau_with_secondary_at(2.49), from_samples = tau_with_secondary_at(2.05);
  const float last_frame = tau_with_secondary_at(0.73 + 4 * 0.37);
  ASSERT_GT(std::abs(thesis - from_samples), 1e-3f);  // the three are told apart
  ASSERT_GT(std::abs(last_frame - from_samples), 1e-3f);
  for (const bool with_samples : {false, true}) {
    RecordingDevice dev;
    Planner planner(c);
    const FramePlan* p = nullptr;
    for (std::size_t i = 0; i < 3; ++i) {
      FrameInput in = input(at(0.01 * sampled[i]), objs, 33.0f, planned[i]);
      if (with_samples) in.camera_ms = sampled[i];
      p = &planner.plan(in, dev);
    }
    EXPECT_NEAR(p->draws[0].importance, with_samples ? from_samples : thesis, 1e-5f);
    if (!with_samples) continue;
    FrameInput same = input(at(0.73), objs, 33.0f, 100.0);
    same.camera_ms = 73.0;
    EXPECT_NEAR(planner.plan(same, dev).draws[0].importance, tau_with_secondary_at(0.73), 1e-5f);
  }
}

// Bakes cost 1 ms and are made only as the budget allows: no floor, no forced bake, no carry.
void one_ms_bakes_in_budget(Config& c) {
  c.initial_bake_ms = 1.0f;
  c.min_bakes_per_frame = -1;
  c.min_bake_fraction = -1.0f;
  c.carry_max_fraction = -1.0f;
  c.debt_max_fraction = -1.0f;
}

// Two trees of two models, both baked in frame 1; the camera then moves 2.5 m sideways and
// one 1 ms bake fits. Returns the tree re-baked and the bake's benefit (object 99: none).
struct Rebake {
  std::uint32_t object = 99;
  float benefit = 0.0f;
};
Rebake rebake_one_of_two(Config c) {
  one_ms_bakes_in_budget(c);
  RecordingDevice dev;
  Planner planner(c);
  const std::vector<VisibleObject> objs{tree(0, {0.0f, 0.0f, -22.0f}, 0),
                                        tree(1, {9.0f, 0.0f, -14.0f}, 1)};
  EXPECT_EQ(planner.plan(input(camera_at({0, 0, 0}), objs, 100.0f), dev).bakes.size(), 2u);
  const FramePlan& p = planner.plan(input(camera_at({2.5f, 0, 0}), objs, 1.5f, 16.0), dev);
  EXPECT_EQ(p.bakes.size(), 1u);
  if (p.bakes.size() != 1u) return {};
  return {p.bakes[0].request.object, p.bakes[0].benefit};
}

TEST(ImpostorPlanner, ImportanceExponentWeighsTheGainAgainstImportance) {
  // rebake_one_of_two(). Tree 0, central and 22 m off: importance 0.226, its impostor at
  // quality 0.890 (gain 0.110). Tree 1, off to the side: importance 0.124, at 0.823 (gain
  // 0.177). One bake (1 ms) fits.
  // The thesis's rank (exponent 1): 0.226 * 0.110 = 0.025 > 0.124 * 0.177 = 0.022, tree 0.
  // The default square root: 0.475 * 0.110 = 0.052 < 0.352 * 0.177 = 0.062, tree 1.
  // (The worst-object term is off: TheWorstTreeWeighsInTheRank has it.)
  for (const float e : {1.0f, 0.0f}) {  // 0: the default, 0.5
    Config c = quiet_config();
    c.importance_exponent = e;
    c.worst_weight = -1.0f;
    const Rebake r = rebake_one_of_two(c);
    EXPECT_EQ(r.object, e == 1.0f ? 0u : 1u) << "exponent " << e;
    // The benefit reported is the thesis's, importance x gain, whatever the rank.
    EXPECT_NEAR(r.benefit, e == 1.0f ? 0.226f * 0.110f : 0.124f * 0.177f, 0.002f);
  }
}

TEST(ImpostorPlanner, TheWorstTreeWeighsInTheRank) {
  // The two trees of ImportanceExponentWeighsTheGainAgainstImportance, with the thesis's rank
  // (exponent 1), which alone picks tree 0 (0.226 * 0.110 = 0.025 > 0.124 * 0.177 = 0.022).
  // Tree 1 is the worst (0.823 against 0.890). Weights: T = 0.226 + 0.124 = 0.350; soft-min
  // shares 1 / (1 + e^(-50 * 0.067)) = 0.966 for tree 1 and 0.034 for tree 0. With the
  // default worst_weight 1: tree 0 0.110 * (0.226 + 0.350 * 0.034) = 0.026, tree 1
  // 0.177 * (0.124 + 0.350 * 0.966) = 0.082: tree 1. Off: tree 0.
  for (const float worst : {0.0f, -1.0f}) {  // 0: the default, 1
    Config c = quiet_config();
    c.importance_exponent = 1.0f;
    c.worst_weight = worst;
    EXPECT_EQ(rebake_one_of_two(c).object, worst == 0.0f ? 1u : 0u) << "worst_weight " << worst;
  }
}

TEST(ImpostorPlanner, AnImpostorsWorstUserIsACandidateToo) {
  // Two trees of one model share one impostor (tree 1's yaw turns its view onto tree 0's).
  // The camera then moves 3 m sideways. Tree 0, central, 20 m off: importance 0.217, quality
  // 0.855; tree 1, small, far and to the side: 0.115 and 0.799, the worst. A fresh impostor
  // gives either 1. (1 - q) * tau: 0.031 against 0.023, so tree 0 is the impostor's one
  // candidate in the thesis's rule, and with worst_weight off it is baked, benefit 0.031.
  // With the default worst_weight 1 the worst user is offered too: sqrt(tau) 0.465 and 0.340,
  // T = 0.805, soft-min shares 0.059 and 0.941 (a gap of 0.055: e^-2.77 = 0.063); ranks
  // 0.145 * (0.465 + 0.805 * 0.059) = 0.074 against 0.201 * (0.340 + 0.805 * 0.941) = 0.220
  // per ms: tree 1 is baked, benefit 0.115 * 0.201 = 0.023.
  for (const float worst : {0.0f, -1.0f}) {
    Config c = quiet_config();
    c.worst_weight = worst;
    one_ms_bakes_in_budget(c);
    RecordingDevice dev;
    Planner planner(c);
    std::vector<VisibleObject> objs{tree(0, {0.0f, 0.0f, -20.0f}, 0),
                                    tree(1, {40.0f, 0.0f, -100.0f}, 0)};
    objs[1].radius = 0.5f;
    objs[1].height = 2.0f;
    objs[1].yaw_deg = -31.8f;
    const FramePlan& p1 = planner.plan(input(camera_at({0, 0, 0}), objs, 1.5f), dev);
    ASSERT_EQ(p1.bakes.size(), 1u);
    ASSERT_EQ(p1.draws[0].current.kind, Kind::impostor);
    ASSERT_EQ(p1.draws[1].current.kind, Kind::impostor);
    ASSERT_EQ(p1.draws[0].current.entry, p1.draws[1].current.entry) << "one shared impostor";
    const FramePlan& p = planner.plan(input(camera_at({3.0f, 0, 0}), objs, 1.5f, 16.0), dev);
    ASSERT_EQ(p.bakes.size(), 1u) << "worst_weight " << worst;
    EXPECT_NEAR(p.draws[0].importance, 0.217f, 0.001f);
    EXPECT_NEAR(p.draws[1].importance, 0.115f, 0.001f);
    const bool on = worst == 0.0f;
    EXPECT_EQ(p.bakes[0].request.object, on ? 1u : 0u) << "worst_weight " << worst;
    EXPECT_NEAR(p.bakes[0].benefit, on ? 0.023f : 0.031f, 0.001f) << "worst_weight " << worst;
  }
}

TEST(ImpostorPlanner, WholeViewDrawnTrueWhenItFits) {
  // Ten trees of one model, three LODs (true: 2, 1 and 0.5 ms), none cached: the analysis
  // counts them at their fallback, LOD 2 (5 ms), and all ten at LOD 0 add 15 ms. The whole
  // view is drawn true when that is at most 0.9 of the free time (the default), and stays so
  // while it is at most all of it; otherwise the frame bakes as usual. A frame drawn all true
  // bakes (for later frames) only with the time that leaves, never forced. The LOD 0 cost must
  // be measured, not the configured guess.
  Config c = quiet_config();
  c.all_true_fraction = 0.0f;    // the default, 0.9
  c.carry_max_fraction = -1.0f;  // no carry: each frame's free time is its budget less 5 ms
  c.debt_max_fraction = -1.0f;
  std::vector<VisibleObject> objs;
  for (std::uint32_t i = 0; i < 10; ++i)
    objs.push_back(tree(i, {-20.0f + 4.0f * static_cast<float>(i), 0.0f, -50.0f}, 0, 3));
  const auto make = [&] {
    auto p = std::make_unique<Planner>(c);
    p->cost().observe_true(0, 0, 2.0f);
    p->cost().observe_true(0, 1, 1.0f);
    p->cost().observe_true(0, 2, 0.5f);
    return p;
  };
  const float fits = 5.0f + 15.0f / 0.9f + 1.0f, edge = 5.0f + 15.0f / 0.95f,
              short_of = 5.0f + 14.5f;
  RecordingDevice dev;
  const auto all_true_at_lod0 = [](const FramePlan& p) {
    for (const DrawItem& d : p.draws)
      if (d.current.kind != Kind::true_geometry || d.current.lod != 0) return false;
    return true;
  };

  auto planner = make();
  const FramePlan& p1 = planner->plan(input(camera_at({0, 0, 0}), objs, fits), dev);
  EXPECT_TRUE(p1.all_true);
  EXPECT_EQ(p1.bakes.size(), 1u) << "2.7 ms left: one bake of 2 ms (the initial estimate)";
  EXPECT_EQ(p1.forced_bakes, 0u);
  EXPECT_EQ(p1.critical, 0u);
  EXPECT_EQ(p1.spare_true, 10u);
  EXPECT_TRUE(all_true_at_lod0(p1));
  EXPECT_FLOAT_EQ(p1.scene_quality, 1.0f);
  EXPECT_LE(p1.planned_ms, p1.budget_ms + 1e-4f);
  const FramePlan& p2 = planner->plan(input(camera_at({0, 0, 0}), objs, edge, 16.0), dev);
  EXPECT_TRUE(p2.all_true) << "within all of the free time, after an all-true frame";
  EXPECT_TRUE(all_true_at_lod0(p2));
  EXPECT_TRUE(p2.bakes.empty()) << "0.8 ms left: no bake fits, and none is forced";
  EXPECT_LE(p2.planned_ms, p2.budget_ms + 1e-4f);
  const FramePlan& p3 = planner->plan(input(camera_at({0, 0, 0}), objs, short_of, 32.0), dev);
  EXPECT_FALSE(p3.all_true) << "15 ms no longer fits 14.5";
  EXPECT_FALSE(p3.bakes.empty());

  // Fresh at the edge: 15 ms is more than 0.9 of 15.8, so the frame bakes.
  const auto fresh_planner = make();
  const FramePlan& fresh = fresh_planner->plan(input(camera_at({0, 0, 0}), objs, edge), dev);
  EXPECT_FALSE(fresh.all_true);
  EXPECT_FALSE(fresh.bakes.empty());
  // Not on a guess: with no true draw or bake of the model measured, the 1 ms initial estimate
  // would make the view look cheap; the frame bakes as usual (and measures). A measured bake
  // stands in for the true draw, from above: 2 ms per tree here adds the same 15 ms.
  Planner guess(c);
  const FramePlan& g1 = guess.plan(input(camera_at({0, 0, 0}), objs, 1000.0f), dev);
  EXPECT_FALSE(g1.all_true);
  EXPECT_FALSE(g1.bakes.empty());
  Planner baked(c);
  baked.cost().observe_bake(0, 0, 2.0f);
  baked.cost().observe_true(0, 2, 0.5f);
  EXPECT_TRUE(baked.plan(input(camera_at({0, 0, 0}), objs, fits), dev).all_true);
  // [off]: never, however loose the budget.
  c.all_true_fraction = -1.0f;
  const auto off_planner = make();
  const FramePlan& off = off_planner->plan(input(camera_at({0, 0, 0}), objs, 1000.0f), dev);
  EXPECT_FALSE(off.all_true);
  EXPECT_FALSE(off.bakes.empty());
}

TEST(ImpostorPlanner, ATreeDrawnTrueWithSpareTimeKeepsItsPlaceAgainstAMarginallyBetterOne) {
  // No impostors (no bake fits), ten trees drawn true at LOD 2 (0.5 ms; LOD 1: 1 ms), 0.6 ms
  // spare (no carry to keep it for a bake): one tree one LOD finer. Frame 1 picks the central tree;
  // frame 2 turns the camera a little toward its neighbour, now a few per cent more important.
  // spare_true_keep 1.5 keeps the first; 1 (no bonus) hands the step over.
  for (const float keep : {0.0f, 1.0f}) {  // 0: the default, 1.5
    Config c = quiet_config();
    c.initial_bake_ms = 1000.0f;
    c.min_bakes_per_frame = -1;
    c.min_bake_fraction = -1.0f;
    c.carry_max_fraction = -1.0f;
    c.spare_true_keep = keep;
    Planner planner(c);
    std::vector<VisibleObject> objs;
    for (std::uint32_t i = 0; i < 10; ++i) {
      objs.push_back(tree(i, {-20.0f + 4.0f * static_cast<float>(i), 0.0f, -50.0f}, 0, 3));
    }
    planner.cost().observe_true(0, 1, 1.0f);
    planner.cost().observe_true(0, 2, 0.5f);
    planner.cost().observe_true(0, 0, 2.0f);
    RecordingDevice dev;
    const auto finer = [](const FramePlan& p) {
      std::vector<std::uint32_t> ids;
      for (const DrawItem& d : p.draws)
        if (d.current.kind == Kind::true_geometry && d.current.lod < 2) ids.push_back(d.object);
      return ids;
    };
    const FramePlan& p1 = planner.plan(input(camera_at({0, 0, 0}), objs, 5.6f), dev);
    ASSERT_TRUE(p1.bakes.empty());
    ASSERT_EQ(finer(p1), std::vector<std::uint32_t>{5}) << "x = 0, straight ahead";
    const glm::vec3 toward = glm::normalize(glm::vec3(-2.5f, 0.0f, -50.0f));
    const FramePlan& p2 = planner.plan(input(camera_at({0, 0, 0}, toward), objs, 5.6f, 16.0), dev);
    EXPECT_GT(p2.draws[4].importance, p2.draws[5].importance);
    EXPECT_LT(p2.draws[4].importance, 1.2f * p2.draws[5].importance);
    EXPECT_EQ(finer(p2), std::vector<std::uint32_t>{keep == 0.0f ? 5u : 4u}) << "keep " << keep;
  }
}

// One tree 50 m ahead, baked from the origin; then the camera circles it by `deg` (same
// distance, looking at it), with no time for a bake (no floor, no forced bake, no carry).
struct OrbitRun {
  std::vector<Kind> shown;  // what the tree showed, frame by frame after the bake
  std::uint64_t failures = 0;
  std::size_t bakes = 0;  // after the first frame
};
OrbitRun orbit_after_a_bake(float deg, int failure_frames, int frames, float last_budget = 0.5f) {
  Config c = quiet_config();
  c.failure_frames = failure_frames;
  c.min_bakes_per_frame = -1;
  c.min_bake_fraction = -1.0f;
  c.carry_max_fraction = -1.0f;
  c.spare_true_fraction = -1.0f;
  c.lead_max_ms = -1.0f;
  Planner planner(c);
  Metrics metrics(c);
  RecordingDevice dev;
  const glm::vec3 centre{0.0f, 0.0f, -50.0f};
  const std::vector<VisibleObject> objs{tree(0, centre)};
  const FramePlan& p0 = planner.plan(input(camera_at({0, 0, 0}), objs, 100.0f), dev);
  EXPECT_EQ(p0.bakes.size(), 1u);
  metrics.observe(p0);
  const float a = glm::radians(deg);
  const glm::vec3 eye = centre + 50.0f * glm::vec3(std::sin(a), 0.0f, std::cos(a));
  OrbitRun r;
  for (int f = 1; f <= frames; ++f) {
    const float budget = f == frames ? last_budget : 0.5f;
    const FramePlan& p = planner.plan(
        input(camera_at(eye, glm::normalize(centre - eye)), objs, budget, 16.0 * f), dev);
    metrics.observe(p);
    r.shown.push_back(p.draws[0].current.kind);
    if (p.draws[0].current.kind == Kind::true_geometry) {
      EXPECT_TRUE(p.draws[0].fallback);
    }
    r.bakes += p.bakes.size();
  }
  r.failures = metrics.report().failures;
  return r;
}

TEST(ImpostorPlanner, AnImpostorPastTheFailureAngleIsShownOneFrameAtMost) {
  using enum Kind;
  // 19 degrees off: within k_dir (20), so usable (gamma_dir 0.05), but at the failure angle
  // (18): the thesis's rule shows it every frame, a failure from the second one on.
  const OrbitRun thesis = orbit_after_a_bake(19.0f, -1, 4);
  EXPECT_EQ(thesis.shown, (std::vector<Kind>{impostor, impostor, impostor, impostor}));
  EXPECT_EQ(thesis.failures, 3u);
  EXPECT_EQ(thesis.bakes, 0u);
  // The default (failure_frames 1) shows it one frame, then draws the tree true (no time for
  // a bake), and keeps it true rather than flicker back to the impostor.
  const OrbitRun guarded = orbit_after_a_bake(19.0f, 0, 4);
  EXPECT_EQ(guarded.shown,
            (std::vector<Kind>{impostor, true_geometry, true_geometry, true_geometry}));
  EXPECT_EQ(guarded.failures, 0u);
  // Two frames allowed: a failure (the thesis's definition), then true.
  const OrbitRun two = orbit_after_a_bake(19.0f, 2, 4);
  EXPECT_EQ(two.shown, (std::vector<Kind>{impostor, impostor, true_geometry, true_geometry}));
  EXPECT_EQ(two.failures, 1u);
  // 17 degrees off is no failure: the impostor stays.
  EXPECT_EQ(orbit_after_a_bake(17.0f, 0, 4).shown,
            (std::vector<Kind>{impostor, impostor, impostor, impostor}));
  // With time for a bake, the guarded tree (no usable impostor: q_old = 0) is baked, and shows
  // the new impostor from the camera.
  const OrbitRun baked = orbit_after_a_bake(19.0f, 0, 3, 100.0f);
  EXPECT_EQ(baked.shown, (std::vector<Kind>{impostor, true_geometry, impostor}));
  EXPECT_EQ(baked.bakes, 1u);
  EXPECT_EQ(baked.failures, 0u);
}

}  // namespace
}  // namespace canopy::impostor
