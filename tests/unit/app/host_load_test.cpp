// Host load from /proc/stat text and CPU seconds (hand-computed shares), and one live sample.
#include "app/host_load.hpp"

#include <gtest/gtest.h>

namespace {

using namespace canopy::app;

TEST(HostLoad, ParsesTheCpuLine) {
  const auto t =
      parse_proc_stat("cpu  5845856 9521 652772 2879127 7688 0 8432 164072 0 0\ncpu0 1 2 3 4\n");
  ASSERT_TRUE(t);
  EXPECT_EQ(t->busy, 5845856u + 9521u + 652772u + 0u + 8432u);
  EXPECT_EQ(t->idle, 2879127u + 7688u);
  EXPECT_EQ(t->steal, 164072u);
  const auto old = parse_proc_stat("cpu 10 0 5 100\n");  // a kernel with four fields
  ASSERT_TRUE(old);
  EXPECT_EQ(old->busy, 15u);
  EXPECT_EQ(old->steal, 0u);
}

TEST(HostLoad, RejectsWhatIsNotACpuLine) {
  EXPECT_FALSE(parse_proc_stat(""));
  EXPECT_FALSE(parse_proc_stat("intr 1 2 3"));
  EXPECT_FALSE(parse_proc_stat("cpu0 1 2 3 4 5 6 7 8"));
  EXPECT_FALSE(parse_proc_stat("cpu 1 2 3"));            // too few fields
  EXPECT_FALSE(parse_proc_stat("cpu 1 2 x 4 5 6 7 8"));  // not a number
  EXPECT_FALSE(parse_proc_stat("cpu 1 2 3 -4 5 6 7 8"));
  EXPECT_FALSE(parse_proc_stat("cpu 1 2 3 99999999999999999999999 5"));  // overflow
}

TEST(HostLoad, SharesOfTheMachine) {
  // 2 CPUs for 1 s at 100 ticks/s = 200 ticks: 120 busy (of which this process 0.9 s = 90),
  // 66 idle, 14 steal.
  const CpuTicks a{1000, 5000, 300};
  const CpuTicks b{1120, 5066, 314};
  const auto l = host_load(a, b, 0.9, 100.0);
  ASSERT_TRUE(l);
  EXPECT_DOUBLE_EQ(l->own, 0.45);
  EXPECT_DOUBLE_EQ(l->other, 0.15);
  EXPECT_DOUBLE_EQ(l->idle, 0.33);
  EXPECT_DOUBLE_EQ(l->steal, 0.07);
  // Own CPU time counted finer than the ticks: never more than the busy share.
  const auto over = host_load(a, b, 5.0, 100.0);
  ASSERT_TRUE(over);
  EXPECT_DOUBLE_EQ(over->own, 0.6);
  EXPECT_DOUBLE_EQ(over->other, 0.0);
}

TEST(HostLoad, BusyNote) {
  HostLoad quiet{0.6, 0.05, 0.34, 0.01, 10.0};
  EXPECT_EQ(busy_note(quiet), "");
  HostLoad shared{0.5, 0.12, 0.31, 0.07, 10.0};
  EXPECT_EQ(busy_note(shared),
            "the host was busy: other processes had 12 % of its CPU and the hypervisor took 7 % "
            "(steal); frame rates are lower than on a quiet machine");
  HostLoad stolen{0.6, 0.02, 0.33, 0.05, 10.0};
  EXPECT_NE(busy_note(stolen).find("hypervisor took 5 %"), std::string::npos) << busy_note(stolen);
  EXPECT_EQ(busy_note(stolen).find("other processes"), std::string::npos);
}

TEST(HostLoad, NoAnswerWithoutTicks) {
  const CpuTicks a{1000, 5000, 300};
  EXPECT_FALSE(host_load(a, a, 0.0, 100.0));                          // no time passed
  EXPECT_FALSE(host_load(CpuTicks{1200, 5000, 300}, a, 0.0, 100.0));  // counters went back
  EXPECT_FALSE(host_load(a, CpuTicks{1100, 5100, 300}, 0.0, 0.0));
  EXPECT_FALSE(host_load(HostSample{}, HostSample{}));
}

TEST(HostLoad, ALiveSampleAddsUp) {
  const HostSample a = sample_host();
  if (!a.ticks) GTEST_SKIP() << "no /proc/stat here";
  // Keep this thread busy long enough for the kernel's ticks to move (100 per second per CPU).
  volatile double x = 0;
  const HostSample t0 = sample_host();
  while (sample_host().wall_s - t0.wall_s < 0.15) x = x + 1.0;
  const auto l = host_load(a, sample_host());
  ASSERT_TRUE(l);
  EXPECT_NEAR(l->own + l->other + l->idle + l->steal, 1.0, 1e-9);
  EXPECT_GT(l->own, 0.0) << "this thread was busy";
  EXPECT_GE(l->other, 0.0);
  EXPECT_GT(l->seconds, 0.14);
}

}  // namespace
