// canopy-impostor-bench: the CPU cost of planning one frame (importance, lookup, planning,
// bookkeeping) for a forest of N instances, camera flying and turning every frame.
// Targets (issue 4): <= 1 ms per frame at 2,560 instances, <= 10 ms at 100,000.
// Reproducible: the flight is periodic (kPeriod frames, a closed circle with the view turning
// twice per lap) and each benchmark times a fixed number of whole periods after the warm-up,
// so every run times the same camera poses whatever Google Benchmark would have chosen.
// The second argument is Config::planner_threads (2 ships); "Time" is wall-clock time per
// frame, which is what the render thread waits, while "CPU" counts the calling thread only.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "impostor/planner.hpp"
#include "impostor/recording_device.hpp"

namespace canopy::impostor {
namespace {

std::vector<VisibleObject> forest(std::uint32_t n) {
  std::vector<VisibleObject> v;
  v.reserve(n);
  const auto side = static_cast<std::uint32_t>(std::ceil(std::sqrt(static_cast<double>(n))));
  const float spacing = 6.0f;
  const float half = 0.5f * spacing * static_cast<float>(side);
  for (std::uint32_t i = 0; i < n; ++i) {
    VisibleObject o;
    o.object = i;
    o.model = i % 4;
    o.lod_count = 3;
    o.centre = {static_cast<float>(i % side) * spacing - half, 5.0f,
                static_cast<float>(i / side) * spacing - half};
    o.radius = 2.5f;
    o.height = 10.0f;
    o.yaw_deg = static_cast<float>((i * 137) % 360);
    v.push_back(o);
  }
  return v;
}

// One lap of the flight: 200 frames = 10 s at 20 FPS. Pose(frame) == pose(frame + kPeriod).
constexpr int kPeriod = 200;
constexpr int kWarmup = 150;

Camera flying(int frame) {
  constexpr float kTwoPi = 6.28318530717958647692f;
  // Phase in [0, 1) from the frame index modulo the period: exactly periodic, no float drift.
  const float phase = static_cast<float>(frame % kPeriod) / static_cast<float>(kPeriod);
  Camera c;
  // A circle of radius 40 m around the forest centre (about 25 m/s).
  c.position = {40.0f * std::sin(kTwoPi * phase), 9.0f, 40.0f * std::cos(kTwoPi * phase)};
  const float yaw = 2.0f * kTwoPi * phase;  // two turns per lap: 72 degrees per second
  c.forward = {-std::sin(yaw), -0.05f, -std::cos(yaw)};
  c.vfov_deg = 60.0f;
  c.width_px = 800;
  c.height_px = 600;
  return c;
}

void BM_PlanFrame(benchmark::State& state) {
  const auto objs = forest(static_cast<std::uint32_t>(state.range(0)));
  RecordingDevice dev;
  dev.keep_calls = false;
  Config cfg;  // defaults: 64 MiB cache, GREMM planner
  cfg.planner_threads = static_cast<int>(state.range(1));
  Planner planner(cfg);
  int frame = 0;
  const auto step = [&] {
    FrameInput in;
    in.camera = flying(frame);
    in.now_ms = 50.0 * frame;
    in.budget_ms = 50.0f;
    in.objects = objs;
    ++frame;
    return planner.plan(in, dev).bakes.size();
  };
  for (int i = 0; i < kWarmup; ++i) step();  // warm the cache (one forced bake a frame at 100k)
  std::size_t bakes = 0;
  const CacheStats before = planner.cache().stats();
  for (auto _ : state) bakes += step();
  const CacheStats after = planner.cache().stats();
  const auto searches =
      static_cast<double>(after.hits + after.misses - before.hits - before.misses);
  // The lookup's cost (thesis 8.4): best_fit() calls per frame, entries each one examined.
  state.counters["searches/frame"] =
      benchmark::Counter(searches, benchmark::Counter::kAvgIterations);
  state.counters["examined/search"] =
      searches > 0.0 ? static_cast<double>(after.examined - before.examined) / searches : 0.0;
  state.counters["bakes/frame"] =
      benchmark::Counter(static_cast<double>(bakes), benchmark::Counter::kAvgIterations);
  state.counters["cache_entries"] = static_cast<double>(planner.cache().size());
  const FramePlan& last = planner.last_plan();
  state.counters["overhead_ms"] = static_cast<double>(last.overhead_ms);
  state.counters["impostors"] = static_cast<double>(last.impostors);
  state.counters["fallbacks"] = static_cast<double>(last.fallbacks);
  state.counters["critical"] = static_cast<double>(last.critical);
}

// Whole laps only (iterations = a multiple of kPeriod), so the mean covers every pose once.
// At 100,000 with one thread and with the helper, in the same run (2,560 is below the size at
// which the helper is used).
BENCHMARK(BM_PlanFrame)->Args({2560, 2})->Iterations(5 * kPeriod)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlanFrame)->Args({100000, 1})->Iterations(kPeriod)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlanFrame)->Args({100000, 2})->Iterations(kPeriod)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace canopy::impostor

BENCHMARK_MAIN();
