// Latency statistics for canopy-load: percentiles over recorded samples. Values, any thread.
#pragma once

#include <cstddef>
#include <vector>

namespace canopy::load {

// Linear-interpolated percentile (the "type 7" definition: rank p/100 * (n-1)) of samples
// sorted ascending. p in [0, 100]. Empty input gives 0.
double percentile_sorted(const std::vector<double>& sorted, double p);

struct Summary {
  std::size_t count = 0;
  double mean = 0.0, p50 = 0.0, p95 = 0.0, p99 = 0.0, max = 0.0;
};
// Sorts a copy; empty input gives all zeros.
Summary summarize(std::vector<double> samples);

// Send times of recent camera messages by seq, to turn an echoed camera_seq into a latency.
// A frame counts once per seq (the first frame that echoes it): the server renders the latest
// camera, so later frames with the same seq are re-renders, not a measure of latency.
class SeqClock {
 public:
  explicit SeqClock(std::size_t capacity = 4096) : slots_(capacity) {}
  void sent(unsigned seq, double t_ms);
  // Milliseconds since `seq` was sent, or a negative value when unknown / already counted.
  double take(unsigned seq, double now_ms);

 private:
  struct Slot {
    unsigned seq = 0;
    double t_ms = 0.0;
    bool live = false;
  };
  std::vector<Slot> slots_;
};

}  // namespace canopy::load
