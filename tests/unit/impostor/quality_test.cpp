#include "impostor/quality.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace canopy::impostor {
namespace {

glm::vec3 yawed(float deg) {
  return {std::sin(glm::radians(deg)), 0.0f, std::cos(glm::radians(deg))};
}

TEST(ImpostorQuality, ViewDirectionEq59) {
  const float k = glm::radians(20.0f);
  // 10 degrees off with k = 20: 1 - 10/20 = 0.5.
  EXPECT_NEAR(gamma_dir(yawed(0), yawed(10), k), 0.5f, 1e-4f);
  EXPECT_NEAR(gamma_dir(yawed(0), yawed(0), k), 1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(gamma_dir(yawed(0), yawed(20.5f), k), 0.0f);  // beyond k
  EXPECT_FLOAT_EQ(gamma_dir(yawed(0), yawed(100), k), 0.0f);    // vo.vr < 0
  // vo.vr slightly above 1 from rounding: clamped, gives 1 and no NaN.
  const glm::vec3 v = yawed(0) * 1.0000005f;
  const float g = gamma_dir(v, v, k);
  EXPECT_TRUE(std::isfinite(g));
  EXPECT_FLOAT_EQ(g, 1.0f);
}

TEST(ImpostorQuality, PerspectiveEq512) {
  // do=10, dr=20, c=2: 10*2/8 = 2.5, 20*2/18 = 2.2222; e = 0.27778; k=1: 1 - 0.27778 = 0.72222.
  EXPECT_NEAR(perspective_error(10.0f, 20.0f, 2.0f), 0.2777778f, 1e-5f);
  EXPECT_NEAR(gamma_persp(10.0f, 20.0f, 2.0f, 1.0f), 0.7222222f, 1e-5f);
  EXPECT_NEAR(gamma_persp(10.0f, 10.0f, 2.0f, 1.0f), 1.0f, 1e-6f);
  // e = 0.27778 >= k = 0.2: quality 0.
  EXPECT_FLOAT_EQ(gamma_persp(10.0f, 20.0f, 2.0f, 0.2f), 0.0f);
  // The singularity d = c and the inside d < c: finite sentinel, quality 0.
  EXPECT_EQ(perspective_error(2.0f, 20.0f, 2.0f), kInfiniteError);
  EXPECT_EQ(perspective_error(20.0f, 1.0f, 2.0f), kInfiniteError);
  EXPECT_FLOAT_EQ(gamma_persp(2.0f, 20.0f, 2.0f, 1.0f), 0.0f);
  EXPECT_FLOAT_EQ(gamma_persp(1e-6f, 20.0f, 2.0f, 1.0f), 0.0f);
  // Far away the perspective hardly changes: 1e7 vs 2e7 with c = 2 -> e ~ 2e-7.
  EXPECT_NEAR(gamma_persp(1e7f, 2e7f, 2.0f, 1.0f), 1.0f, 1e-5f);
  EXPECT_TRUE(std::isfinite(perspective_error(NAN, 1.0f, 0.5f)));
}

TEST(ImpostorQuality, LodEq514) {
  EXPECT_FLOAT_EQ(gamma_lod(0.6f, 100.0f, 0.0f), 0.6f);  // k off: the plain value
  EXPECT_FLOAT_EQ(gamma_lod(1.5f, 100.0f, 0.0f), 1.0f);
  EXPECT_FLOAT_EQ(lod_quality(0, 0.7f), 1.0f);
  EXPECT_NEAR(lod_quality(2, 0.7f), 0.49f, 1e-6f);  // 0.7^2
}

TEST(ImpostorQuality, LodEq514OnScreen) {
  // An LOD with half the detail on a tree 64 texels across misses 0.5 * 64 = 32 px of 128.
  EXPECT_NEAR(gamma_lod(0.5f, 64.0f, 128.0f), 0.75f, 1e-6f);
  EXPECT_NEAR(gamma_lod(0.8f, 40.0f, 128.0f), 1.0f - 8.0f / 128.0f, 1e-6f);
  EXPECT_FLOAT_EQ(gamma_lod(0.5f, 256.0f, 128.0f), 0.0f);  // e = 128 = k: nothing left
  EXPECT_FLOAT_EQ(gamma_lod(0.5f, 0.0f, 128.0f), 1.0f);    // nothing on screen to lose
  // The full LOD loses nothing however near; a coarse one everything at any huge size.
  EXPECT_FLOAT_EQ(gamma_lod(1.0f, 1e9f, 128.0f), 1.0f);
  EXPECT_FLOAT_EQ(gamma_lod(0.99f, 1e9f, 128.0f), 0.0f);
  EXPECT_FLOAT_EQ(gamma_lod(0.99f, INFINITY, 128.0f), 0.0f);
  // k <= 0 (off) is the thesis's plain quality value.
  EXPECT_FLOAT_EQ(gamma_lod(0.6f, 500.0f, 0.0f), 0.6f);
  // Never NaN.
  for (float q : {NAN, -1.0f, 0.0f, 0.5f, 2.0f})
    for (float r : {NAN, -5.0f, 0.0f, 1e-6f, 1e7f, INFINITY})
      for (float k : {NAN, -1.0f, 0.0f, 1e-3f, 128.0f}) {
        const float g = gamma_lod(q, r, k);
        EXPECT_TRUE(g >= 0.0f && g <= 1.0f) << q << " " << r << " " << k;
      }
}

TEST(ImpostorQuality, ResolutionEq515To518) {
  // rs = 800, wi = 4, d = 10, tan = 1: ws = 2*10*1 = 20, ri* = 800*4/20 = 160.
  EXPECT_NEAR(optimal_texels(800.0f, 4.0f, 10.0f, 1.0f), 160.0f, 1e-3f);
  EXPECT_NEAR(gamma_res(128.0f, 160.0f, 512.0f), 0.64f, 1e-6f);  // (128/160)^2
  EXPECT_FLOAT_EQ(gamma_res(256.0f, 160.0f, 512.0f), 1.0f);      // ri >= ri*
  EXPECT_FLOAT_EQ(gamma_res(512.0f, 1000.0f, 512.0f), 1.0f);     // ri >= rmax
  // d = 1e-6: ri* is capped, finite.
  const float r = optimal_texels(800.0f, 4.0f, 1e-6f, 1e-3f);
  EXPECT_TRUE(std::isfinite(r));
  EXPECT_GT(gamma_res(64.0f, r, 512.0f), -1.0f);
}

TEST(ImpostorQuality, ObjectQualityEq58) {
  const Config cfg = Config{}.resolved();  // w = 1, 0.5, 1, 0.5 (sum 3)
  // (1*0.5 + 0.5*0.722222 + 1*0.6 + 0.5*0.64) / 3 = (0.5+0.361111+0.6+0.32)/3 = 0.5937037
  EXPECT_NEAR(object_quality(cfg, {0.5f, 0.722222f, 0.6f, 0.64f}), 0.5937037f, 1e-6f);
  EXPECT_FLOAT_EQ(object_quality(cfg, {}), 1.0f);
}

TEST(ImpostorQuality, SceneQualityEq57) {
  const Config cfg = Config{}.resolved();  // cmin = cmax = 0.25, cmean = 1
  SceneQuality s;
  EXPECT_FLOAT_EQ(s.value(cfg), 1.0f);  // empty scene
  EXPECT_FLOAT_EQ(s.min(), 1.0f);
  EXPECT_FLOAT_EQ(s.mean(), 1.0f);
  s.add(1.0f, 0.5f);
  s.add(0.5f, 0.3f);
  s.add(0.2f, 0.2f);
  // mean = (0.5 + 0.15 + 0.04)/1.0 = 0.69; (0.25*0.2 + 0.25*1 + 1*0.69)/1.5 = 0.99/1.5 = 0.66
  EXPECT_NEAR(s.value(cfg), 0.66f, 1e-6f);
  EXPECT_FLOAT_EQ(s.min(), 0.2f);  // its parts, as the frame log shows them
  EXPECT_NEAR(s.mean(), 0.69f, 1e-6f);
  // All importances zero: plain mean (1+0.5)/2 = 0.75; (0.25*0.5 + 0.25*1 + 0.75)/1.5 = 0.75
  SceneQuality z;
  z.add(1.0f, 0.0f);
  z.add(0.5f, 0.0f);
  EXPECT_NEAR(z.value(cfg), 0.75f, 1e-6f);
  EXPECT_NEAR(z.mean(), 0.75f, 1e-6f);
}

}  // namespace
}  // namespace canopy::impostor
