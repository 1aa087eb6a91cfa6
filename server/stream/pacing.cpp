#include "stream/pacing.hpp"

#include <algorithm>
#include <cmath>

namespace canopy::stream {

Pacer::Pacer(const PacerConfig& config) : config_(config) { set_target_fps(config.target_fps); }

void Pacer::set_target_fps(double fps) {
  config_.target_fps = std::isfinite(fps) && fps > 0.0 ? std::clamp(fps, 0.1, 1000.0) : 30.0;
}

std::int64_t Pacer::period_us() const {
  return static_cast<std::int64_t>(std::llround(1e6 / config_.target_fps));
}

void Pacer::on_camera(std::int64_t now_us) {
  dirty_ = true;
  refine_pending_ = true;
  if (camera_seen_) {
    const std::int64_t gap = now_us - last_camera_us_;
    if (gap >= kMinIntervalUs && gap < kMaxIntervalUs)
      interval_us_ = interval_us_ > 0 ? (3 * interval_us_ + gap) / 4 : gap;
  }
  camera_seen_ = true;
  last_camera_us_ = now_us;
}

std::int64_t Pacer::latch_wait_until(std::int64_t now_us) const {
  if (config_.latch_wait_us <= 0 || interval_us_ <= 0) return now_us;  // interval: cameras seen
  // A frame that started behind its schedule (frames running over their period, at their
  // floors on a slow host) is not delayed further: there the wait would only cost frames.
  if (start_lateness_us_ > period_us() / kLateFraction) return now_us;
  const std::int64_t max_wait = std::min(config_.latch_wait_us, interval_us_ / 2);
  const std::int64_t due = last_camera_us_ + interval_us_ + kLatchSlackUs;
  // Overdue (the camera stopped, or is late): nothing to predict. Too far: the camera in hand
  // is fresh enough.
  if (due <= now_us || due - now_us > max_wait) return now_us;
  return due;
}

void Pacer::on_change() {
  dirty_ = true;
  refine_pending_ = true;
}

void Pacer::prune(std::int64_t now_us) {
  while (!unacked_.empty() && now_us - unacked_.front().second >= config_.ack_timeout_us)
    unacked_.pop_front();
}

Decision Pacer::decide(std::int64_t now_us) {
  prune(now_us);
  const std::uint32_t busy = queued_ + unacked();
  if (busy >= config_.max_in_flight) {
    // Wait for an ack, a send, or the oldest unacked frame to time out.
    if (!unacked_.empty()) return {FrameKind::none, unacked_.front().second + config_.ack_timeout_us};
    return {};
  }
  // A session that never rendered is due at once (time 0): "now" would move with the clock and
  // lose every time against overdue sessions, starving new viewers under overload.
  const std::int64_t next_allowed = ever_started_ ? std::max(schedule_us_, earliest_us_) : 0;
  const bool still = !camera_seen_ || now_us - last_camera_us_ >= config_.still_us;
  if (dirty_) {
    // A settings change or the spawn view while the camera is still goes straight to refined.
    return {still ? FrameKind::refined : FrameKind::moving, std::max(next_allowed, std::int64_t{0})};
  }
  if (refine_pending_) {
    const std::int64_t still_at = camera_seen_ ? last_camera_us_ + config_.still_us : now_us;
    return {FrameKind::refined, std::max(next_allowed, still_at)};
  }
  return {};
}

bool Pacer::moving(std::int64_t now_us) const {
  return camera_seen_ && now_us - last_camera_us_ < config_.still_us;
}

double planned_fps(double own_fps, double demand_fps, bool refined) {
  const auto rate = [](double v) { return v > 0.0 && std::isfinite(v) ? v : 0.0; };
  const double fps = std::max(rate(own_fps), rate(demand_fps));
  return refined ? std::max(1.0, fps / 2.0) : std::max(fps, 0.1);
}

void Pacer::on_render_start(FrameKind kind, std::int64_t now_us) {
  if (kind == FrameKind::none) return;
  dirty_ = false;
  if (kind == FrameKind::refined) refine_pending_ = false;
  // Frames keep to a schedule of one per period, so a frame that started late is made up by
  // starting the following ones early, none less than half a period after the one before:
  // render times that scatter around the period (the planner carries unused time over and
  // repays overruns) then average the target rate instead of losing every overshoot. The
  // schedule itself never moves for lateness under kCatchUpPeriods: when the spacing floor
  // moved it instead (lateness past half a period forgiven), the stream lost 1-2 % of its
  // frames to overruns the planner had already repaid. A frame that far behind (a stall, or
  // the first after an idle spell) starts a new schedule rather than a burst of catch-up frames.
  const std::int64_t period = period_us();
  start_lateness_us_ = ever_started_ ? now_us - schedule_us_ : 0;
  const bool on_schedule = ever_started_ && now_us - schedule_us_ < kCatchUpPeriods * period;
  schedule_us_ = (on_schedule ? schedule_us_ : now_us) + period;
  earliest_us_ = now_us + period / 2;
  ever_started_ = true;
  ++queued_;
}

void Pacer::on_discarded() {
  if (queued_ > 0) --queued_;
}

void Pacer::on_sent(std::uint32_t frame_id, std::int64_t now_us) {
  if (queued_ > 0) --queued_;
  unacked_.emplace_back(frame_id, now_us);
  // Bounded whatever the caller does: never more entries than the flow-control window.
  while (unacked_.size() > std::max<std::uint32_t>(config_.max_in_flight, 1)) unacked_.pop_front();
}

bool Pacer::on_ack(std::uint32_t frame_id) {
  // Acks are cumulative: acking frame N also releases every earlier frame still in flight.
  const auto it = std::find_if(unacked_.begin(), unacked_.end(),
                               [&](const auto& e) { return e.first == frame_id; });
  if (it == unacked_.end()) return false;
  unacked_.erase(unacked_.begin(), it + 1);
  return true;
}

bool RateWindow::allow(std::int64_t now_us) {
  if (limit_ == 0) {
    refused_ = true;
    return false;
  }
  if (count_ == accepted_.size()) {  // full: the oldest must be a second old
    if (now_us - accepted_[next_] < 1'000'000) {
      refused_ = true;
      return false;
    }
  } else {
    ++count_;
  }
  accepted_[next_] = now_us;
  next_ = (next_ + 1) % accepted_.size();
  return true;
}

bool RateWindow::report_due(std::int64_t now_us) {
  if (!refused_ || now_us < last_report_us_ + 1'000'000) return false;
  refused_ = false;
  last_report_us_ = now_us;
  return true;
}

bool ErrorBudget::add(std::int64_t now_us) {
  errors_.push_back(now_us);
  while (!errors_.empty() && now_us - errors_.front() >= window_us_) errors_.pop_front();
  return static_cast<int>(errors_.size()) > budget_;
}

bool ErrorBudget::may_reply(std::int64_t now_us) { return reply_window_.allow(now_us); }

}  // namespace canopy::stream
