// canopy::gl::GpuTimer — how long GL work took, for the learned cost model (GREMM eq 5.6).
// On a GPU: GL_TIME_ELAPSED queries, read back a frame or more later (never stalls).
// On a software rasteriser (llvmpipe executes at flush): glFinish around the work and the
// CPU clock, which is exact there and immediately available.
// Usage: timer.begin(tag); ...GL work...; timer.end(); later timer.collect(fn).
// Render thread only; one measurement open at a time (no nesting).
#pragma once

#include <epoxy/gl.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <vector>

namespace canopy::gl {

struct TimerTag {
  uint32_t kind = 0, model = 0, lod = 0, count = 0;
};

class GpuTimer {
 public:
  explicit GpuTimer(bool use_queries) : queries_(use_queries) {}
  GpuTimer(const GpuTimer&) = delete;
  GpuTimer& operator=(const GpuTimer&) = delete;
  ~GpuTimer();

  void begin(const TimerTag& tag);
  void end();
  // Calls fn(tag, milliseconds) for every finished measurement, oldest first.
  void collect(const std::function<void(const TimerTag&, double)>& fn);
  bool uses_queries() const { return queries_; }
  // Software path only: while off, begin() and end() do nothing (no glFinish, no result), so
  // the caller can time a sample of its frames. Timer queries measure regardless.
  void set_sampling(bool on) { sampling_ = on; }
  bool sampling() const { return sampling_; }

 private:
  struct Pending {
    TimerTag tag;
    GLuint query = 0;
    double ms = -1;  // known already (software path)
  };
  bool queries_;
  bool sampling_ = true;
  bool open_ = false;
  std::vector<Pending> pending_;
  std::vector<GLuint> free_queries_;
  TimerTag open_tag_;
  GLuint open_query_ = 0;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace canopy::gl
