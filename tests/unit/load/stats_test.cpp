#include "load/stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace cl = canopy::load;

TEST(Percentile, EmptyIsZero) {
  EXPECT_EQ(cl::percentile_sorted({}, 50.0), 0.0);
  const cl::Summary s = cl::summarize({});
  EXPECT_EQ(s.count, 0u);
  EXPECT_EQ(s.p99, 0.0);
}

TEST(Percentile, SingleSampleIsEveryPercentile) {
  for (double p : {0.0, 50.0, 95.0, 100.0}) EXPECT_EQ(cl::percentile_sorted({7.5}, p), 7.5);
}

TEST(Percentile, LinearInterpolationOnOneToHundred) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  // rank = p/100 * 99: p50 -> 49.5 -> between 50 and 51.
  EXPECT_DOUBLE_EQ(cl::percentile_sorted(v, 50.0), 50.5);
  EXPECT_DOUBLE_EQ(cl::percentile_sorted(v, 95.0), 1.0 + 0.95 * 99.0);
  EXPECT_DOUBLE_EQ(cl::percentile_sorted(v, 99.0), 1.0 + 0.99 * 99.0);
  EXPECT_DOUBLE_EQ(cl::percentile_sorted(v, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(cl::percentile_sorted(v, 100.0), 100.0);
  EXPECT_DOUBLE_EQ(cl::percentile_sorted(v, 150.0), 100.0);  // clamped
}

TEST(Summary, SortsItsInputAndIsMonotonic) {
  std::vector<double> v;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 200.0);
  for (int i = 0; i < 1000; ++i) v.push_back(u(rng));
  std::vector<double> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  const cl::Summary s = cl::summarize(v);
  EXPECT_EQ(s.count, 1000u);
  EXPECT_EQ(s.max, sorted.back());
  EXPECT_DOUBLE_EQ(s.p50, 0.5 * (sorted[499] + sorted[500]));
  EXPECT_LE(s.p50, s.p95);
  EXPECT_LE(s.p95, s.p99);
  EXPECT_LE(s.p99, s.max);
  double sum = 0;
  for (double x : v) sum += x;
  EXPECT_NEAR(s.mean, sum / 1000.0, 1e-9);
}

TEST(SeqClock, LatencyOncePerSeq) {
  cl::SeqClock c(16);
  c.sent(5, 100.0);
  EXPECT_DOUBLE_EQ(c.take(5, 130.0), 30.0);
  EXPECT_LT(c.take(5, 140.0), 0.0);  // a second frame with the same seq is not latency
  EXPECT_LT(c.take(6, 140.0), 0.0);  // never sent
}

TEST(SeqClock, OldSeqOverwrittenAfterCapacity) {
  cl::SeqClock c(4);
  c.sent(1, 10.0);
  c.sent(5, 20.0);  // same slot as 1
  EXPECT_LT(c.take(1, 30.0), 0.0);
  EXPECT_DOUBLE_EQ(c.take(5, 30.0), 10.0);
}
