#include "load/stats.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace canopy::load {

double percentile_sorted(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(rank));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double frac = rank - static_cast<double>(lo);
  return sorted[lo] + frac * (sorted[hi] - sorted[lo]);
}

Summary summarize(std::vector<double> samples) {
  Summary s;
  if (samples.empty()) return s;
  std::sort(samples.begin(), samples.end());
  s.count = samples.size();
  s.mean = std::accumulate(samples.begin(), samples.end(), 0.0) / static_cast<double>(s.count);
  s.p50 = percentile_sorted(samples, 50.0);
  s.p95 = percentile_sorted(samples, 95.0);
  s.p99 = percentile_sorted(samples, 99.0);
  s.max = samples.back();
  return s;
}

void SeqClock::sent(unsigned seq, double t_ms) {
  if (slots_.empty()) return;
  slots_[seq % slots_.size()] = Slot{seq, t_ms, true};
}

double SeqClock::take(unsigned seq, double now_ms) {
  if (slots_.empty()) return -1.0;
  Slot& s = slots_[seq % slots_.size()];
  if (!s.live || s.seq != seq) return -1.0;
  s.live = false;
  return now_ms - s.t_ms;
}

}  // namespace canopy::load
