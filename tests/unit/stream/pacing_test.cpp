// Pacer, RateWindow, ErrorBudget and Hub driven by a fake clock (microseconds as arguments).
#include "stream/pacing.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <thread>
#include <vector>

#include "stream/session.hpp"

namespace {

using namespace canopy::stream;

constexpr std::int64_t kMs = 1000;

// Plays the render thread: starts a frame whenever one is due; the "socket" sends it at once.
struct Sim {
  Pacer p;
  std::uint32_t next_id = 1;
  std::vector<std::pair<std::int64_t, FrameKind>> started;
  explicit Sim(PacerConfig c) : p(c) {}
  // Returns the kind started (none if nothing was due).
  FrameKind step(std::int64_t now, bool send = true, bool ack = true) {
    const Decision d = p.decide(now);
    if (d.kind == FrameKind::none || d.due_us > now) return FrameKind::none;
    p.on_render_start(d.kind, now);
    started.emplace_back(now, d.kind);
    if (send) {
      const std::uint32_t id = next_id++;
      p.on_sent(id, now);
      if (ack) {
        EXPECT_TRUE(p.on_ack(id));
      }
    }
    return d.kind;
  }
};

TEST(Pacer, SpawnFrameIsRefinedThenIdle) {
  Sim s({.target_fps = 30});
  EXPECT_EQ(s.step(0), FrameKind::refined);  // nothing moved yet: the spawn view is a still view
  for (std::int64_t t = 1; t < 2000; ++t) EXPECT_EQ(s.step(t * kMs), FrameKind::none);
  EXPECT_EQ(s.p.decide(2000 * kMs).due_us, -1);  // nothing to do until an event
}

TEST(Pacer, MovingWhileCamerasArriveWithinStillUs) {
  Pacer p({.target_fps = 30, .still_us = 100 * kMs});
  EXPECT_FALSE(p.moving(0));  // no camera yet: the spawn view is still
  p.on_camera(50 * kMs);
  EXPECT_TRUE(p.moving(50 * kMs));
  EXPECT_TRUE(p.moving(149 * kMs));
  EXPECT_FALSE(p.moving(150 * kMs));  // quiet for still_us: the refined frame's turn
  p.on_camera(400 * kMs);
  EXPECT_TRUE(p.moving(400 * kMs));
}

TEST(PlannedFps, SessionsSharingTheRenderThreadArePlannedAtTheirSum) {
  // One session: its own rate; a refined frame half of it (twice the budget).
  EXPECT_DOUBLE_EQ(planned_fps(30, 30, false), 30.0);
  EXPECT_DOUBLE_EQ(planned_fps(30, 30, true), 15.0);
  // Four moving sessions at 30: each frame is planned for 120 a second, so all four fit.
  EXPECT_DOUBLE_EQ(planned_fps(30, 120, false), 120.0);
  EXPECT_DOUBLE_EQ(planned_fps(30, 120, true), 60.0);
  // Mixed rates: a 10 FPS session beside a 50 FPS one is planned at 60 too.
  EXPECT_DOUBLE_EQ(planned_fps(10, 60, false), 60.0);
  // Never below the session's own rate, and a refined frame at 1 frame/s at least.
  EXPECT_DOUBLE_EQ(planned_fps(30, 12, false), 30.0);
  EXPECT_DOUBLE_EQ(planned_fps(1, 1, true), 1.0);
  // Rates that are not positive numbers count as none.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_DOUBLE_EQ(planned_fps(nan, 60, false), 60.0);
  EXPECT_DOUBLE_EQ(planned_fps(30, nan, false), 30.0);
  EXPECT_DOUBLE_EQ(planned_fps(30, inf, false), 30.0);
  EXPECT_DOUBLE_EQ(planned_fps(-5, -inf, true), 1.0);
  EXPECT_DOUBLE_EQ(planned_fps(0, 0, false), 0.1);
}

TEST(Pacer, NewSessionIsDueBeforeOverdueOnes) {
  // Under overload every started session is overdue (due in the past). A session that never
  // rendered must still sort first, or the render thread (earliest due first) starves it.
  Sim old_session({.target_fps = 30});
  old_session.step(0);
  old_session.p.on_camera(10 * kMs);
  const std::int64_t now = 5000 * kMs;
  const Decision overdue = old_session.p.decide(now);
  ASSERT_NE(overdue.kind, FrameKind::none);
  EXPECT_LT(overdue.due_us, now);
  Pacer fresh({.target_fps = 30});
  const Decision first = fresh.decide(now);
  ASSERT_NE(first.kind, FrameKind::none);
  EXPECT_LT(first.due_us, overdue.due_us);
}

TEST(Pacer, MovingCameraPacedAtTargetFps) {
  Sim s({.target_fps = 25});
  s.step(0);
  int moving = 0;
  // Camera messages every 5 ms for one second; frames must come at most every 40 ms.
  for (std::int64_t t = 1 * kMs; t <= 1000 * kMs; t += kMs) {
    if (t % (5 * kMs) == 0) s.p.on_camera(t);
    if (s.step(t) == FrameKind::moving) ++moving;
  }
  EXPECT_GE(moving, 24);
  EXPECT_LE(moving, 26);
  for (std::size_t i = 2; i < s.started.size(); ++i)
    EXPECT_GE(s.started[i].first - s.started[i - 1].first, 40 * kMs);
}

// Renders a moving camera (messages every 5 ms) for `ms`, each frame taking render_ms(n) of the
// render thread; returns the start times.
template <class RenderMs>
std::vector<std::int64_t> render_moving(Sim& s, std::int64_t ms, RenderMs render_ms) {
  std::vector<std::int64_t> starts;
  std::int64_t busy_until = 0;
  for (std::int64_t t = 1 * kMs; t <= ms * kMs; t += 100) {  // 0.1 ms steps
    if (t % (5 * kMs) == 0) s.p.on_camera(t);
    if (t < busy_until || s.step(t) == FrameKind::none) continue;
    busy_until = t + render_ms(starts.size()) * kMs;
    starts.push_back(t);
  }
  return starts;
}

// How many of the start times fall in [from_ms, to_ms).
std::int64_t starts_in(const std::vector<std::int64_t>& starts, std::int64_t from_ms,
                       std::int64_t to_ms) {
  return std::count_if(starts.begin(), starts.end(),
                       [&](std::int64_t t) { return t >= from_ms * kMs && t < to_ms * kMs; });
}

// Catching up never starts a frame less than half a period (30 FPS) after the one before.
void expect_half_a_period_apart(const std::vector<std::int64_t>& starts) {
  for (std::size_t n = 1; n < starts.size(); ++n)
    EXPECT_GE(starts[n] - starts[n - 1], 33'333 / 2)
        << "frame " << n << ": at most half a period early";
}

TEST(Pacer, LateFramesAreMadeUpSoTheRateAveragesTheTarget) {
  // The planner carries unused time over, so render times alternate around the 33.3 ms period.
  // Waiting a full period after each start gave 1000 / ((42 + 33.3) / 2) = 26.6 frames/s.
  Sim s({.target_fps = 30});
  s.step(0);
  const auto starts = render_moving(s, 3000, [](std::size_t n) { return n % 2 ? 24 : 42; });
  EXPECT_GE(starts_in(starts, 1000, 3000), 59);  // 30 per second, the mean render time being 33 ms
  EXPECT_LE(starts_in(starts, 1000, 3000), 61);
  for (std::int64_t from = 0; from + 1000 <= 3000; from += 50)
    EXPECT_LE(starts_in(starts, from, from + 1000), 31)
        << "never above the target over a second, from " << from;
  expect_half_a_period_apart(starts);
}

TEST(Pacer, LatenessUnderTwoPeriodsIsMadeUpInFull) {
  // Frame 4 overruns by 40 ms (1.2 periods), the rest take 20 ms. The frames after it start
  // early, half a period apart at the closest, until they are back on the first schedule:
  // nothing is forgiven (forgiving lateness past half a period cost the stream 1-2 % of its
  // frames), so the rate over the run is the target's.
  Sim s({.target_fps = 30});
  s.step(0);
  const auto starts = render_moving(s, 1000, [](std::size_t n) { return n == 4 ? 73 : 20; });
  ASSERT_GE(starts.size(), 25u);
  EXPECT_GT(starts[5] - 6 * 33'333, 30 * kMs) << "the frame after the overrun starts late";
  for (std::size_t n = 10; n < starts.size(); ++n)
    EXPECT_NEAR(double(starts[n]), double(std::int64_t(n + 1) * 33'333), 100.0) << "frame " << n;
  expect_half_a_period_apart(starts);
}

TEST(Pacer, CatchingUpPassesTheTargetByAtMostThreeFramesASecond) {
  // Frame 4 overruns by 63 ms (1.9 periods, just under a new schedule) and the rest are quick:
  // four frames half a period apart make it up, so some second holds 32 frames.
  Sim s({.target_fps = 30});
  s.step(0);
  const auto starts = render_moving(s, 2500, [](std::size_t n) { return n == 4 ? 96 : 5; });
  std::int64_t most = 0;
  for (std::int64_t from = 0; from + 1000 <= 2500; from += 1)
    most = std::max(most, starts_in(starts, from, from + 1000));
  EXPECT_GE(most, 32) << "the lateness was made up";
  EXPECT_LE(most, 33) << "at most three frames over the target in any second";
}

TEST(Pacer, TwoPeriodsBehindStartsANewSchedule) {
  Sim s({.target_fps = 30});
  s.step(0);
  // Frame 4 overruns by 77 ms (2.3 periods): the schedule restarts at the late frame, and the
  // quick frames after it keep a full period apart.
  const auto starts = render_moving(s, 1000, [](std::size_t n) { return n == 4 ? 110 : 5; });
  ASSERT_GT(starts.size(), 15u);
  EXPECT_GT(starts[5] - 6 * 33'333, 2 * 33'333);
  for (std::size_t n = 6; n < starts.size(); ++n)
    EXPECT_GE(starts[n] - starts[n - 1], 33'333 - 100) << "frame " << n << ": no catch-up burst";
}

TEST(Pacer, AStallStartsANewScheduleInsteadOfABurst) {
  Sim s({.target_fps = 30});
  s.step(0);
  // Frame 3 stalls for 300 ms (nine periods); the frames after it are quick.
  const auto starts = render_moving(s, 1500, [](std::size_t n) { return n == 3 ? 300 : 5; });
  ASSERT_GT(starts.size(), 10u);
  for (std::size_t i = 5; i < starts.size(); ++i)
    EXPECT_GE(starts[i] - starts[i - 1], 33'333 - 100) << "frame " << i << ": no catch-up burst";
}

TEST(Pacer, RefinedFrameAboutStillUsAfterTheCameraStops) {
  Sim s({.target_fps = 30, .still_us = 100 * kMs});
  s.step(0);
  s.p.on_camera(1000 * kMs);
  EXPECT_EQ(s.step(1000 * kMs), FrameKind::moving);
  std::int64_t refined_at = -1;
  for (std::int64_t t = 1001 * kMs; t < 1500 * kMs; t += kMs)
    if (s.step(t) == FrameKind::refined) refined_at = t;
  EXPECT_EQ(refined_at, 1100 * kMs);
  // A new camera cancels nothing: it is drawn moving, and refined again later.
  s.p.on_camera(1600 * kMs);
  EXPECT_EQ(s.step(1600 * kMs), FrameKind::moving);
  EXPECT_EQ(s.p.decide(1650 * kMs).kind, FrameKind::refined);
  EXPECT_EQ(s.p.decide(1650 * kMs).due_us, 1700 * kMs);
}

TEST(Pacer, SettingsChangeWhileStillRedrawsRefined) {
  Sim s({});
  s.step(0);
  s.p.on_change();
  EXPECT_EQ(s.step(500 * kMs), FrameKind::refined);
  EXPECT_EQ(s.step(900 * kMs), FrameKind::none);
}

TEST(Pacer, AtMostTwoFramesInFlightWithoutAcks) {
  Sim s({.target_fps = 60, .max_in_flight = 2, .ack_timeout_us = 1000 * kMs});
  int started = 0;
  for (std::int64_t t = 0; t < 900 * kMs; t += kMs) {
    s.p.on_camera(t);
    if (s.step(t, /*send=*/true, /*ack=*/false) != FrameKind::none) ++started;
  }
  EXPECT_EQ(started, 2);
  EXPECT_EQ(s.p.unacked(), 2u);
  // After the ack timeout the oldest frame stops blocking: a client that never acks gets fewer
  // frames, not none.
  EXPECT_EQ(s.p.decide(900 * kMs).due_us, 1000 * kMs);
  s.p.on_camera(1000 * kMs);
  EXPECT_NE(s.step(1000 * kMs, true, false), FrameKind::none);
}

TEST(Pacer, PipelineFramesCountAndAckIsCumulative) {
  Pacer p({.target_fps = 1000, .max_in_flight = 2});
  p.on_camera(0);
  p.on_render_start(FrameKind::moving, 0);
  p.on_camera(1 * kMs);
  p.on_render_start(FrameKind::moving, 1 * kMs);
  EXPECT_EQ(p.queued(), 2u);
  p.on_camera(2 * kMs);
  EXPECT_EQ(p.decide(2 * kMs).kind, FrameKind::none);  // two in the pipeline: wait
  p.on_discarded();                                    // newest-only replaced one of them
  EXPECT_EQ(p.decide(3 * kMs).kind, FrameKind::moving);
  p.on_sent(1, 3 * kMs);
  p.on_render_start(FrameKind::moving, 3 * kMs);
  p.on_sent(2, 4 * kMs);
  EXPECT_EQ(p.unacked(), 2u);
  EXPECT_FALSE(p.on_ack(99));  // unknown ids are ignored
  EXPECT_TRUE(p.on_ack(2));    // acks frame 1 too
  EXPECT_EQ(p.unacked(), 0u);
  EXPECT_FALSE(p.on_ack(1));
}

TEST(Pacer, UnackedListStaysBoundedWhateverTheCallerDoes) {
  Pacer p({.max_in_flight = 2});
  for (std::uint32_t i = 1; i <= 1000; ++i) p.on_sent(i, std::int64_t(i));
  EXPECT_EQ(p.unacked(), 2u);
  EXPECT_EQ(p.queued(), 0u);  // never underflows
}

TEST(Pacer, TargetFpsChangeChangesPeriodAndBadValuesFallBack) {
  Pacer p({.target_fps = 10});
  EXPECT_EQ(p.period_us(), 100'000);
  p.set_target_fps(50);
  EXPECT_EQ(p.period_us(), 20'000);
  p.set_target_fps(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(p.period_us(), 33'333);
  p.set_target_fps(-5);
  EXPECT_DOUBLE_EQ(p.target_fps(), 30.0);
}

// Cameras every `gap` µs from t = 0 to `last` (inclusive).
void feed_cameras(Pacer& p, std::int64_t gap, std::int64_t last) {
  for (std::int64_t t = 0; t <= last; t += gap) p.on_camera(t);
}

TEST(Pacer, LatchWaitsOnlyForACameraDueWithinHalfItsInterval) {
  Pacer p;  // latch_wait_us 8 ms
  EXPECT_EQ(p.latch_wait_until(5 * kMs), 5 * kMs) << "no camera yet";
  p.on_camera(0);
  EXPECT_EQ(p.camera_interval_us(), 0);
  EXPECT_EQ(p.latch_wait_until(14 * kMs), 14 * kMs) << "one camera: no interval to predict from";
  // 60 cameras a second: the last at 1,000,020 µs, the next due about 16,667 µs later.
  const std::int64_t gap = 16'667, last = 60 * gap;
  feed_cameras(p, gap, last);
  EXPECT_NEAR(double(p.camera_interval_us()), double(gap), 1.0);
  const std::int64_t due = last + p.camera_interval_us() + 500;  // 0.5 ms past the prediction
  EXPECT_EQ(p.latch_wait_until(last + 2 * kMs), last + 2 * kMs) << "fresh: 15 ms to the next";
  EXPECT_EQ(p.latch_wait_until(due - 8 * kMs - 1), due - 8 * kMs - 1) << "just over 8 ms to wait";
  EXPECT_EQ(p.latch_wait_until(due - 8 * kMs), due) << "8 ms: wait";
  EXPECT_EQ(p.latch_wait_until(last + 14 * kMs), due);
  EXPECT_EQ(p.latch_wait_until(due), due) << "due now: no wait";
  EXPECT_EQ(p.latch_wait_until(last + 20 * kMs), last + 20 * kMs) << "overdue: nothing to wait for";
  EXPECT_EQ(p.latch_wait_until(last + 500 * kMs), last + 500 * kMs) << "the camera stopped";
}

TEST(Pacer, LatchWaitIsBoundedByHalfTheIntervalAndTheConfig) {
  // 100 cameras a second: at most 5 ms (half the interval), though the config allows 8.
  Pacer fast;
  feed_cameras(fast, 10 * kMs, 500 * kMs);
  const std::int64_t due = 510 * kMs + 500;
  EXPECT_EQ(fast.latch_wait_until(due - 5 * kMs - 1), due - 5 * kMs - 1);
  EXPECT_EQ(fast.latch_wait_until(due - 5 * kMs), due);
  // 30 cameras a second with latch_wait_us 2 ms: the config bounds it.
  Pacer capped({.latch_wait_us = 2 * kMs});
  feed_cameras(capped, 33 * kMs, 990 * kMs);
  const std::int64_t due30 = (990 + 33) * kMs + 500;
  EXPECT_EQ(capped.latch_wait_until(due30 - 2 * kMs - 1), due30 - 2 * kMs - 1);
  EXPECT_EQ(capped.latch_wait_until(due30 - 2 * kMs), due30);
  // latch_wait_us 0: never.
  Pacer off({.latch_wait_us = 0});
  feed_cameras(off, 16 * kMs, 960 * kMs);
  for (std::int64_t now = 960 * kMs; now < 990 * kMs; now += 100)
    EXPECT_EQ(off.latch_wait_until(now), now);
  // Whatever the moment, a wait never passes the bound.
  for (std::int64_t now = 500 * kMs; now < 530 * kMs; now += 37) {
    const std::int64_t until = fast.latch_wait_until(now);
    EXPECT_GE(until, now);
    EXPECT_LE(until - now, 5 * kMs);
  }
}

TEST(Pacer, LatchDoesNotDelayAFrameThatStartedLate) {
  Pacer p;  // 30 FPS: a period of 33,333 µs, so "late" is over 8,333 µs behind the schedule
  const std::int64_t period = p.period_us();
  p.on_render_start(FrameKind::moving, 0);  // the schedule: the next frame at one period
  p.on_render_start(FrameKind::moving, period + 9 * kMs);  // 9 ms behind it
  const std::int64_t gap = 16'667, last = 60 * gap;
  feed_cameras(p, gap, last);
  const std::int64_t due = last + p.camera_interval_us() + 500;
  EXPECT_EQ(p.latch_wait_until(last + 14 * kMs), last + 14 * kMs) << "a late frame: no wait";
  p.on_render_start(FrameKind::moving, 2 * period + 8 * kMs);  // 8 ms behind: not late
  EXPECT_EQ(p.latch_wait_until(last + 14 * kMs), due);
  p.on_render_start(FrameKind::moving, 3 * period - 10 * kMs);  // early, making up
  EXPECT_EQ(p.latch_wait_until(last + 14 * kMs), due);
}

TEST(Pacer, CameraIntervalIgnoresPausesAndRepeats) {
  Pacer p;
  feed_cameras(p, 1'000 * kMs, 5'000 * kMs);  // one a second: pauses, not an interval
  EXPECT_EQ(p.camera_interval_us(), 0);
  EXPECT_EQ(p.latch_wait_until(5'900 * kMs), 5'900 * kMs);
  p.on_camera(5'000 * kMs);  // the same moment again (two messages in one read): no gap
  EXPECT_EQ(p.camera_interval_us(), 0);
  for (int k = 1; k <= 20; ++k) p.on_camera(5'000 * kMs + k * 20 * kMs);
  EXPECT_NEAR(double(p.camera_interval_us()), double(20 * kMs), 1.0);
  p.on_camera(5'400 * kMs + 600 * kMs);  // a pause of 0.6 s: the interval stays
  EXPECT_NEAR(double(p.camera_interval_us()), double(20 * kMs), 1.0);
  p.on_camera(6'000 * kMs + 500);  // read together with the one before: not a gap either
  EXPECT_NEAR(double(p.camera_interval_us()), double(20 * kMs), 1.0);
}

TEST(RateWindow, LimitsPerSecondAndReportsOncePerWindow) {
  RateWindow r(3);
  EXPECT_TRUE(r.allow(0));
  EXPECT_TRUE(r.allow(1));
  EXPECT_TRUE(r.allow(2));
  EXPECT_FALSE(r.report_due(3));
  EXPECT_FALSE(r.allow(3));
  EXPECT_FALSE(r.allow(4));
  EXPECT_TRUE(r.report_due(5));
  EXPECT_FALSE(r.report_due(6));
  EXPECT_TRUE(r.allow(1'000'000));  // a second after the first
  EXPECT_FALSE(r.report_due(1'000'001));
  EXPECT_FALSE(r.allow(1'000'000));  // the oldest kept (at 1) is not a second old
  EXPECT_FALSE(r.report_due(1'000'003)) << "at most one report a second";
  EXPECT_TRUE(r.report_due(1'000'006));
}

TEST(RateWindow, ABurstAcrossASecondBoundaryIsLimitedToo) {
  // Fixed calendar seconds let all five through (two before the boundary, three after).
  RateWindow r(3);
  EXPECT_TRUE(r.allow(999'990));
  EXPECT_TRUE(r.allow(999'995));
  EXPECT_TRUE(r.allow(1'000'000));
  EXPECT_FALSE(r.allow(1'000'001));
  EXPECT_FALSE(r.allow(1'000'002));
  EXPECT_TRUE(r.report_due(1'000'003));
  // Sustained at the limit (one every third of a second), nothing is refused.
  for (int i = 1; i <= 30; ++i) EXPECT_TRUE(r.allow(1'999'990 + std::int64_t(i) * 333'334)) << i;
  EXPECT_FALSE(r.report_due(12'000'000));
}

TEST(ErrorBudget, ElevenErrorsInTenSecondsExhaustTheBudget) {
  ErrorBudget b;
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(b.add(std::int64_t(i) * 100 * kMs));
  EXPECT_TRUE(b.add(1000 * kMs));
  ErrorBudget slow;
  for (int i = 0; i < 50; ++i) EXPECT_FALSE(slow.add(std::int64_t(i) * 1100 * kMs));  // 1 per 1.1 s: fine
}

TEST(ErrorBudget, RepliesLimitedToTenPerSecond) {
  ErrorBudget b;
  int replies = 0;
  for (int i = 0; i < 100; ++i) replies += b.may_reply(std::int64_t(i) * kMs) ? 1 : 0;
  EXPECT_EQ(replies, 10);
  EXPECT_TRUE(b.may_reply(1'000'000 + 1));
}

TEST(Hub, WritableIdsAreDedupedAndWakeIsCalled) {
  Hub hub;
  int wakes = 0;
  hub.set_wake([&] { ++wakes; });
  hub.post_writable(3);
  hub.post_writable(3);
  hub.post_writable(4);
  EXPECT_EQ(wakes, 3);
  EXPECT_EQ(hub.take_writable(), (std::vector<std::uint64_t>{3, 4}));
  EXPECT_TRUE(hub.take_writable().empty());
}

TEST(Hub, RemoveMarksClosedAndDropsTheOutbox) {
  Hub hub;
  auto s = std::make_shared<Session>(7, PacerConfig{});
  s->outbox = EncodedFrame{};
  hub.add(s);
  EXPECT_EQ(hub.size(), 1u);
  hub.remove(7);
  EXPECT_EQ(hub.size(), 0u);
  EXPECT_TRUE(s->closed);
  EXPECT_FALSE(s->outbox.has_value());
}

TEST(Hub, NotifyWakesTheRenderWait) {
  Hub hub;
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    hub.notify_render();
  });
  const std::int64_t t0 = now_us();
  std::uint64_t seen = 0;
  hub.wait_render(t0 + 5'000'000, seen);
  const std::int64_t waited = now_us() - t0;
  t.join();
  EXPECT_LT(waited, 2'000'000);
}

}  // namespace
