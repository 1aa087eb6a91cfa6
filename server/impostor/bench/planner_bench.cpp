// canopy-impostor-bench: the CPU cost of planning one frame (importance, lookup, planning,
// bookkeeping) for a forest of N instances, camera flying and turning every frame.
// Targets (issue 4): <= 1 ms per frame at 2,560 instances, <= 10 ms at 100,000.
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

Camera flying(int frame) {
  const float t = static_cast<float>(frame) * 0.05f;  // 20 FPS clock, seconds
  Camera c;
  c.position = {40.0f * std::sin(t * 0.3f), 9.0f, 40.0f * std::cos(t * 0.2f)};
  const float yaw = t * 1.2f;  // about 70 degrees per second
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
  Planner planner;  // defaults: 64 MiB cache, GREMM planner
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
  for (int i = 0; i < 150; ++i) step();  // warm the cache (one forced bake a frame at 100k)
  std::size_t bakes = 0;
  for (auto _ : state) bakes += step();
  state.counters["bakes/frame"] =
      benchmark::Counter(static_cast<double>(bakes), benchmark::Counter::kAvgIterations);
  state.counters["cache_entries"] = static_cast<double>(planner.cache().size());
  const FramePlan& last = planner.last_plan();
  state.counters["overhead_ms"] = static_cast<double>(last.overhead_ms);
  state.counters["impostors"] = static_cast<double>(last.impostors);
  state.counters["fallbacks"] = static_cast<double>(last.fallbacks);
  state.counters["critical"] = static_cast<double>(last.critical);
}

BENCHMARK(BM_PlanFrame)->Arg(2560)->Arg(100000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace canopy::impostor

BENCHMARK_MAIN();
