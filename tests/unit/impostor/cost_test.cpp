#include "impostor/cost.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace canopy::impostor {
namespace {

TEST(ImpostorCost, InitialEstimatesBeforeSamples) {
  const CostModel m;  // defaults: bake 2 ms, true 1 ms, quad 0.002 ms
  EXPECT_FLOAT_EQ(m.bake_ms(3, 0), 2.0f);
  EXPECT_FLOAT_EQ(m.true_ms(3, 1), 1.0f);
  EXPECT_FLOAT_EQ(m.quad_ms(), 0.002f);
}

TEST(ImpostorCost, EmaEq56) {
  CostModel m;                 // k = 0.2
  m.observe_bake(1, 0, 4.0f);  // the first sample replaces the guess: 4
  EXPECT_FLOAT_EQ(m.bake_ms(1, 0), 4.0f);
  m.observe_bake(1, 0, 6.0f);  // (1-0.2)*4 + 0.2*6 = 3.2 + 1.2 = 4.4
  EXPECT_FLOAT_EQ(m.bake_ms(1, 0), 4.4f);
  m.observe_bake(1, 0, 1.0f);  // 0.8*4.4 + 0.2*1 = 3.52 + 0.2 = 3.72
  EXPECT_NEAR(m.bake_ms(1, 0), 3.72f, 1e-6f);
  EXPECT_FLOAT_EQ(m.bake_ms(1, 1), 2.0f);  // other LODs are separate
  EXPECT_FLOAT_EQ(m.bake_ms(0, 0), 2.0f);  // other models too
}

TEST(ImpostorCost, CustomRateAndBadSamples) {
  Config c;
  c.cost_ema_k = 0.5f;
  CostModel m(c);
  m.observe_true(0, 2, 2.0f);
  m.observe_true(0, 2, 4.0f);  // 0.5*2 + 0.5*4 = 3
  EXPECT_FLOAT_EQ(m.true_ms(0, 2), 3.0f);
  m.observe_true(0, 2, NAN);
  m.observe_true(0, 2, -1.0f);
  m.observe_true(0, 2, INFINITY);
  EXPECT_FLOAT_EQ(m.true_ms(0, 2), 3.0f);
}

TEST(ImpostorCost, QuadsArePerQuad) {
  CostModel m;
  m.observe_quads(100, 0.5f);  // 0.005 ms per quad
  EXPECT_FLOAT_EQ(m.quad_ms(), 0.005f);
  m.observe_quads(0, 10.0f);  // no quads: ignored
  EXPECT_FLOAT_EQ(m.quad_ms(), 0.005f);
}

TEST(ImpostorCost, MeasuredTrueCostIsNeverTheGuess) {
  CostModel m;
  EXPECT_FALSE(m.measured_true_ms(0, 0).has_value()) << "nothing seen: only the 1 ms guess";
  m.observe_bake(0, 0, 5.0f);  // a bake draws the same geometry: it stands in, from above
  ASSERT_TRUE(m.measured_true_ms(0, 0).has_value());
  EXPECT_FLOAT_EQ(*m.measured_true_ms(0, 0), 5.0f);
  EXPECT_FLOAT_EQ(m.true_ms(0, 0), 1.0f) << "the estimate itself is untouched";
  m.observe_true(0, 0, 3.0f);  // the true draw, once measured, wins
  EXPECT_FLOAT_EQ(*m.measured_true_ms(0, 0), 3.0f);
  EXPECT_FALSE(m.measured_true_ms(0, 1).has_value()) << "per LOD";
  EXPECT_FALSE(m.measured_true_ms(7, 0).has_value()) << "per model";
  m.observe_true(1, 0, NAN);  // a bad sample is no measurement
  EXPECT_FALSE(m.measured_true_ms(1, 0).has_value());
}

}  // namespace
}  // namespace canopy::impostor
