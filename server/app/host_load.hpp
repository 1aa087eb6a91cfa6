// canopy::app host load — how busy the machine was while a measurement ran, from Linux's
// /proc/stat and getrusage: the share of all CPU time that went to this process, to every other
// process, to nothing (idle), and, on a virtual machine, to other guests (steal: time the
// hypervisor ran someone else while this guest wanted the CPU).
//
// PURPOSE
//   Frame rates on a shared host move with its load. A report that says the host had 7 % steal
//   or another process on a quarter of the CPU explains a slow run, so runs can be compared
//   (or rerun) on evidence rather than on a guess about "a slow spell".
// USAGE
//   const app::HostSample a = app::sample_host();
//   ... the measurement ...
//   const auto load = app::host_load(a, app::sample_host());   // empty without /proc/stat
//   report["host"] = app::host_json<nlohmann::json>(load, std::thread::hardware_concurrency());
//   if (load && !app::busy_note(*load).empty()) warn(app::busy_note(*load));
// DOES NOT
//   Attribute other processes' time to names, or work where /proc/stat is missing (host_load
//   is then empty). Each sample is two small reads: call it around a run, not per frame.
// THREADING
//   Free functions, no state; sample_host() may be called from any thread.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace canopy::app {

// Clock ticks (USER_HZ) since boot, from /proc/stat's first line ("cpu ...").
struct CpuTicks {
  std::uint64_t busy = 0;   // user + nice + system + irq + softirq
  std::uint64_t idle = 0;   // idle + iowait
  std::uint64_t steal = 0;  // given to other guests by the hypervisor
};

// Parses the text of /proc/stat; empty when the "cpu " line is missing or malformed.
std::optional<CpuTicks> parse_proc_stat(std::string_view text);

struct HostSample {
  std::optional<CpuTicks> ticks;
  double own_cpu_s = 0.0;  // this process's user + system CPU time (all its threads)
  double wall_s = 0.0;     // a monotonic clock
};

HostSample sample_host();

struct HostLoad {
  // Fractions of all the machine's CPU time between the samples (they sum to 1).
  double own = 0.0;    // this process
  double other = 0.0;  // every other process (and the kernel's work for them)
  double idle = 0.0;
  double steal = 0.0;
  double seconds = 0.0;  // wall time between the samples
};

// "" on a quiet host; otherwise one sentence for stderr naming what took the CPU, e.g. "the
// host was busy: other processes had 12 % of its CPU and the hypervisor took 7 % (steal);
// frame rates are lower than on a quiet machine". Busy: other > kBusyOther or steal >
// kBusySteal.
inline constexpr double kBusyOther = 0.10, kBusySteal = 0.03;
std::string busy_note(const HostLoad& load);

// Empty without /proc/stat or with no ticks between the samples.
std::optional<HostLoad> host_load(const HostSample& before, const HostSample& after);
// The same, from tick counts and this process's CPU seconds (for tests): own is clamped to
// the busy share, since both clocks tick at their own granularity.
std::optional<HostLoad> host_load(const CpuTicks& before, const CpuTicks& after, double own_cpu_s,
                                  double ticks_per_second);

// The "host" object of the reports (canopy-bench, stream_measure): null without a measurement.
// Json is a JSON type built from initializer lists (nlohmann::json); a template so this module
// needs no JSON library of its own.
template <class Json>
Json host_json(const std::optional<HostLoad>& l, unsigned cpus) {
  if (!l) return Json(nullptr);
  return Json{{"cpus", cpus},
              {"own_cpu_fraction", l->own},
              {"other_cpu_fraction", l->other},
              {"idle_fraction", l->idle},
              {"steal_fraction", l->steal},
              {"seconds", l->seconds}};
}

}  // namespace canopy::app
