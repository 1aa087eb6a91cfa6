#include "timer.hpp"

namespace canopy::gl {

GpuTimer::~GpuTimer() {
  for (const Pending& p : pending_)
    if (p.query) glDeleteQueries(1, &p.query);
  if (!free_queries_.empty()) glDeleteQueries(GLsizei(free_queries_.size()), free_queries_.data());
}

void GpuTimer::begin(const TimerTag& tag) {
  open_tag_ = tag;
  open_ = queries_ || sampling_;
  if (!open_) return;
  if (queries_) {
    if (free_queries_.empty()) {
      GLuint q = 0;
      glGenQueries(1, &q);
      free_queries_.push_back(q);
    }
    open_query_ = free_queries_.back();
    free_queries_.pop_back();
    glBeginQuery(GL_TIME_ELAPSED, open_query_);
  } else {
    glFinish();
    t0_ = std::chrono::steady_clock::now();
  }
}

void GpuTimer::end() {
  if (!open_) return;
  open_ = false;
  if (queries_) {
    glEndQuery(GL_TIME_ELAPSED);
    pending_.push_back({open_tag_, open_query_, -1});
    open_query_ = 0;
  } else {
    glFinish();
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0_).count();
    pending_.push_back({open_tag_, 0, ms});
  }
}

void GpuTimer::collect(const std::function<void(const TimerTag&, double)>& fn) {
  size_t done = 0;
  for (; done < pending_.size(); ++done) {
    Pending& p = pending_[done];
    if (p.query) {
      GLint available = 0;
      glGetQueryObjectiv(p.query, GL_QUERY_RESULT_AVAILABLE, &available);
      if (!available) break;  // results arrive in order
      GLuint64 ns = 0;
      glGetQueryObjectui64v(p.query, GL_QUERY_RESULT, &ns);
      p.ms = double(ns) / 1e6;
      free_queries_.push_back(p.query);
    }
    fn(p.tag, p.ms);
  }
  pending_.erase(pending_.begin(), pending_.begin() + long(done));
}

}  // namespace canopy::gl
