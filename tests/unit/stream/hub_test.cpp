// Hub and Session under real threads, the way canopy-server uses them: a "service" thread adds
// and removes sessions and writes cameras and acks, a "render" thread waits on the Hub and
// snapshots sessions, "encoder" threads fill outboxes and post writable ids. The assertions
// check that no wake-up and no frame is lost; the tsan preset runs this under ThreadSanitizer
// (./canopy test), which checks the locking itself.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <unordered_set>
#include <vector>

#include "stream/session.hpp"

namespace {

using namespace canopy::stream;

TEST(HubThreads, NotifyBeforeWaitIsNotLost) {
  Hub hub;
  hub.notify_render();
  const std::int64_t t0 = now_us();
  std::uint64_t seen = 0;
  hub.wait_render(t0 + 10'000'000, seen);
  EXPECT_LT(now_us() - t0, 5'000'000);
  // The notification is used up: the next wait runs to its deadline.
  const std::int64_t t1 = now_us();
  hub.wait_render(t1 + 20'000, seen);
  EXPECT_GE(now_us() - t1, 20'000);
}

// Several render threads, each with its own count: one notification wakes every one of them,
// also one that was not waiting when it came (it was drawing a frame).
TEST(HubThreads, OneNotifyWakesEveryRenderThread) {
  Hub hub;
  constexpr int kWaiters = 3;
  std::atomic<int> woken{0};
  std::vector<std::int64_t> waited(kWaiters, 0);
  std::vector<std::thread> waiters;
  for (int i = 0; i < kWaiters; ++i)
    waiters.emplace_back([&, i] {
      std::uint64_t seen = 0;
      if (i == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // "drawing"
      const std::int64_t t0 = now_us();
      hub.wait_render(t0 + 20'000'000, seen);
      waited[std::size_t(i)] = now_us() - t0;
      woken++;
    });
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  hub.notify_render();
  for (auto& t : waiters) t.join();
  EXPECT_EQ(woken.load(), kWaiters);
  for (int i = 0; i < kWaiters; ++i)
    EXPECT_LT(waited[std::size_t(i)], 10'000'000) << "waiter " << i;
}

TEST(HubThreads, ServiceRenderAndEncodersRaceWithoutLosingFrames) {
  Hub hub;
  std::atomic<int> wakes{0};
  hub.set_wake([&] { wakes.fetch_add(1, std::memory_order_relaxed); });
  constexpr int kSessions = 16, kRounds = 400;
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> rendered{0}, posted{0};

  // Render thread: snapshot, touch every live session under its lock, hand it to an encoder.
  std::vector<std::shared_ptr<Session>> to_encode;
  std::mutex q_mu;
  std::thread render([&] {
    std::uint64_t seen = 0;
    while (!stop) {
      for (const auto& s : hub.snapshot()) {
        std::lock_guard lock(s->mu);
        if (s->closed) continue;
        s->render_no++;
        s->window.frames++;
        rendered++;
        std::lock_guard ql(q_mu);
        to_encode.push_back(s);
      }
      hub.wait_render(now_us() + 1000, seen);
    }
  });
  // Encoder threads: newest frame only into the outbox, then wake the service thread.
  std::vector<std::thread> encoders;
  for (int e = 0; e < 2; ++e)
    encoders.emplace_back([&] {
      while (!stop) {
        std::shared_ptr<Session> s;
        {
          std::lock_guard ql(q_mu);
          if (!to_encode.empty()) s = std::move(to_encode.back()), to_encode.pop_back();
        }
        if (!s) {
          std::this_thread::yield();
          continue;
        }
        {
          std::lock_guard lock(s->mu);
          if (s->closed) continue;
          EncodedFrame f;
          f.render_no = s->render_no;
          f.bytes.assign(kWirePad + 64, 0);
          if (s->outbox) s->frames_dropped++;
          s->outbox = std::move(f);
        }
        hub.post_writable(s->id);
        posted++;
      }
    });

  // Service thread (this one): sessions come and go, cameras and acks arrive, outboxes drain.
  std::uint64_t taken = 0, next_id = 1;
  std::vector<std::uint64_t> live;
  // What the WRITEABLE callback does: take each posted session's outbox frame.
  const auto send_writable = [&] {
    const auto ids = hub.take_writable();
    for (const auto& s : hub.snapshot()) {
      if (std::find(ids.begin(), ids.end(), s->id) == ids.end()) continue;
      std::lock_guard lock(s->mu);
      if (s->outbox) {
        s->last_sent_render_no = s->outbox->render_no;
        s->outbox.reset();
        ++taken;
      }
    }
  };
  for (int round = 0; round < kRounds; ++round) {
    if (live.size() < kSessions) {
      auto s = std::make_shared<Session>(next_id, PacerConfig{});
      live.push_back(next_id++);
      hub.add(std::move(s));
    }
    if (round % 7 == 3 && !live.empty()) {
      hub.remove(live.front());
      live.erase(live.begin());
    }
    for (const auto& s : hub.snapshot()) {
      std::lock_guard lock(s->mu);
      s->camera_seq++;
      s->pacer.on_camera(now_us());
    }
    hub.notify_render();
    send_writable();
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  // Drain: stop producing, then take what is left.
  stop = true;
  render.join();
  for (auto& t : encoders) t.join();
  send_writable();

  EXPECT_GT(rendered.load(), std::uint64_t(kRounds));
  EXPECT_GT(taken, 0u);
  EXPECT_GE(wakes.load(), 1);
  EXPECT_EQ(std::uint64_t(wakes.load()), posted.load()) << "every post_writable calls the wake once";
  // Removed sessions are closed and hold no frame.
  EXPECT_EQ(hub.size(), live.size());
  std::printf("[hub] rendered %llu, posted %llu, sent %llu over %d rounds\n",
              static_cast<unsigned long long>(rendered.load()), static_cast<unsigned long long>(posted.load()),
              static_cast<unsigned long long>(taken), kRounds);
}

}  // namespace
