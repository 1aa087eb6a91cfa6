#include "app/host_load.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

namespace canopy::app {

std::optional<CpuTicks> parse_proc_stat(std::string_view text) {
  // "cpu  user nice system idle iowait irq softirq steal guest guest_nice" (guest time is
  // already inside user and nice, so it is not added again).
  if (text.substr(0, 4) != "cpu ") return std::nullopt;
  const std::string_view line = text.substr(0, text.find('\n'));
  std::uint64_t v[8] = {};  // fields a kernel does not have stay 0 (steal: since 2.6.11)
  std::size_t at = 4;
  for (int i = 0; i < 8; ++i) {
    while (at < line.size() && line[at] == ' ') ++at;
    if (at == line.size()) {
      if (i < 4) return std::nullopt;
      break;
    }
    const char* end = line.data() + line.size();
    const auto r = std::from_chars(line.data() + at, end, v[i]);
    if (r.ec != std::errc() || (r.ptr != end && *r.ptr != ' ')) return std::nullopt;
    at = std::size_t(r.ptr - line.data());
  }
  CpuTicks t;
  t.busy = v[0] + v[1] + v[2] + v[5] + v[6];
  t.idle = v[3] + v[4];
  t.steal = v[7];
  return t;
}

HostSample sample_host() {
  HostSample s;
  std::ifstream f("/proc/stat");
  if (f) {
    std::string line;
    std::getline(f, line);
    s.ticks = parse_proc_stat(line);
  }
  rusage ru{};
  if (getrusage(RUSAGE_SELF, &ru) == 0)
    s.own_cpu_s = double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                  double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e6;
  s.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  return s;
}

std::optional<HostLoad> host_load(const CpuTicks& a, const CpuTicks& b, double own_cpu_s,
                                  double ticks_per_second) {
  if (b.busy < a.busy || b.idle < a.idle || b.steal < a.steal || ticks_per_second <= 0)
    return std::nullopt;
  const double busy = double(b.busy - a.busy), idle = double(b.idle - a.idle),
               steal = double(b.steal - a.steal);
  const double total = busy + idle + steal;
  if (total <= 0) return std::nullopt;
  HostLoad l;
  l.own = std::clamp(own_cpu_s * ticks_per_second, 0.0, busy) / total;
  l.other = busy / total - l.own;
  l.idle = idle / total;
  l.steal = steal / total;
  return l;
}

std::string busy_note(const HostLoad& l) {
  const bool other = l.other > kBusyOther, steal = l.steal > kBusySteal;
  if (!other && !steal) return "";
  char buf[240];
  if (other && steal)
    std::snprintf(buf, sizeof buf,
                  "other processes had %.0f %% of its CPU and the hypervisor took %.0f %% (steal)",
                  100 * l.other, 100 * l.steal);
  else if (other)
    std::snprintf(buf, sizeof buf, "other processes had %.0f %% of its CPU", 100 * l.other);
  else
    std::snprintf(buf, sizeof buf, "the hypervisor took %.0f %% of its CPU (steal)", 100 * l.steal);
  return std::string("the host was busy: ") + buf +
         "; frame rates are lower than on a quiet machine";
}

std::optional<HostLoad> host_load(const HostSample& before, const HostSample& after) {
  if (!before.ticks || !after.ticks) return std::nullopt;
  const long hz = sysconf(_SC_CLK_TCK);
  auto l = host_load(*before.ticks, *after.ticks, after.own_cpu_s - before.own_cpu_s,
                     double(hz > 0 ? hz : 100));
  if (l) l->seconds = after.wall_s - before.wall_s;
  return l;
}

}  // namespace canopy::app
