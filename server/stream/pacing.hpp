// canopy::stream pacing and flow control — pure logic, no sockets, no GL, no clock of its own.
//
// PURPOSE
//   Decides, per session, WHEN the render thread should draw the next frame and WHAT kind it
//   is (a "moving" frame at the lower JPEG quality, or the full-quality "refined" still frame
//   after the camera stopped). Frames keep to a schedule of one per period: lateness is made
//   up by starting the following frames early (never less than half a period apart), so the
//   rate averages the target and never exceeds it over a second by more than three frames; a
//   frame two periods or more behind starts a new schedule (no burst after a stall). It
//   enforces flow control: at most `max_in_flight` frames per session are either in the
//   pipeline (rendering/encoding/waiting for the socket) or sent and not yet acked. A frame
//   that was never acked stops counting after `ack_timeout_us`, so a client that does not ack
//   still receives (fewer) frames. At the late latch it says whether a camera message is due
//   soon enough to wait for (latch_wait_until). planned_fps gives the rate a frame is planned
//   for when sessions share the render thread. Also: RateWindow (messages per second) and
//   ErrorBudget (SPEC.md section 6: 10 errors / 10 s, 10 replies / s).
// USAGE
//   Pacer p({.target_fps = 30});
//   p.on_camera(now);                            // a camera message arrived
//   Decision d = p.decide(now);                  // kind none: wait for an event (or d.due_us)
//   if (d.kind != FrameKind::none && d.due_us <= now) { p.on_render_start(d.kind, now); ... }
//   p.on_sent(frame_id, now) / p.on_discarded() / p.on_ack(frame_id)
//   if (p.latch_wait_until(now) > now) ...       // about to draw: a camera is due, wait for it
//   planned_fps(own, sum over p.moving(now) sessions' target_fps, refined)  // the frame's rate
// DOES NOT
//   Lock, sleep, read a clock or know about sessions: every time is an argument (µs, any
//   monotonic epoch), so the unit tests drive it with a fake clock.
// THREADING
//   Not thread-safe. In the server each Pacer lives inside a stream::Session and is only
//   touched with that session's mutex held (service thread, render thread, encoder threads).
#pragma once

#include <cstdint>
#include <deque>
#include <limits>
#include <utility>
#include <vector>

namespace canopy::stream {

enum class FrameKind : std::uint8_t { none, moving, refined };

struct PacerConfig {
  double target_fps = 30.0;             // frames per second while there is something to draw
  std::uint32_t max_in_flight = 2;      // pipeline + sent-but-unacked frames
  std::int64_t still_us = 100'000;      // camera quiet this long -> the refined frame is due
  std::int64_t ack_timeout_us = 1'000'000;  // an unacked frame stops blocking after this
  std::int64_t latch_wait_us = 8'000;       // longest wait at the latch for a camera due (0: none)
};

struct Decision {
  FrameKind kind = FrameKind::none;
  std::int64_t due_us = -1;  // when to render (kind != none) or to ask again (kind none); -1: on an event
};

class Pacer {
 public:
  explicit Pacer(const PacerConfig& config = {});

  void set_target_fps(double fps);
  double target_fps() const { return config_.target_fps; }
  std::int64_t period_us() const;

  void on_camera(std::int64_t now_us);  // the view moved: draw, then refine when it stops
  void on_change();                     // settings changed: draw once more (refined if still)

  // What to do now. Prunes acks that timed out (hence not const).
  Decision decide(std::int64_t now_us);
  // The camera moved within still_us: the session wants frames at its target rate.
  bool moving(std::int64_t now_us) const;

  void on_render_start(FrameKind kind, std::int64_t now_us);  // a frame enters the pipeline
  void on_discarded();                         // a pipeline frame was dropped unsent
  void on_sent(std::uint32_t frame_id, std::int64_t now_us);  // a pipeline frame hit the socket
  bool on_ack(std::uint32_t frame_id);         // false: not a frame in flight (ignored)

  // The render thread is about to draw a moving frame from the newest camera (the late latch).
  // If cameras arrive at a steady interval, the next is due within min(latch_wait_us, half
  // that interval) and the frame did not start over a quarter period behind its schedule, the
  // time to wait for it until; otherwise now_us (no wait). A camera half
  // an interval old or more is then traded for one a fraction of a millisecond old, at the
  // price of a wait no longer than that age: the frame's latency (camera received -> frame
  // sent) drops by about the camera's age, and its send is later by the wait.
  std::int64_t latch_wait_until(std::int64_t now_us) const;
  std::int64_t camera_interval_us() const { return interval_us_; }  // 0: not known yet

  std::uint32_t queued() const { return queued_; }
  std::uint32_t unacked() const { return static_cast<std::uint32_t>(unacked_.size()); }

 private:
  void prune(std::int64_t now_us);

  PacerConfig config_;
  bool dirty_ = true;             // something new to draw (starts true: the spawn frame)
  bool refine_pending_ = true;    // the refined frame for the current view is not drawn yet
  bool ever_started_ = false;
  std::int64_t last_camera_us_ = 0;
  bool camera_seen_ = false;
  // Smoothed gap between camera messages, from gaps of kMinIntervalUs to kMaxIntervalUs (0:
  // not known): shorter ones are messages read together, longer ones pauses.
  std::int64_t interval_us_ = 0;
  static constexpr std::int64_t kMinIntervalUs = 1'000, kMaxIntervalUs = 250'000;
  static constexpr std::int64_t kLatchSlackUs = 500;  // past the predicted arrival
  // How far behind its schedule the last frame started (negative: early), set by
  // on_render_start; over period / kLateFraction, latch_wait_until does not wait.
  std::int64_t start_lateness_us_ = 0;
  static constexpr std::int64_t kLateFraction = 4;
  // A frame this many periods behind its schedule starts a new one instead of being made up.
  static constexpr std::int64_t kCatchUpPeriods = 2;
  std::int64_t schedule_us_ = 0;  // when the next frame is due on the schedule (once started)
  std::int64_t earliest_us_ = 0;  // and the earliest it may start: half a period after the last
  std::uint32_t queued_ = 0;
  std::deque<std::pair<std::uint32_t, std::int64_t>> unacked_;  // (frame id, send time)
};

// At most `per_second` events in any one second (a sliding window over the accepted events'
// times, kept in a ring of that size): allow() is false beyond it. Fixed calendar-second
// windows let twice the rate through across a boundary, and a burst split by one was not
// limited at all.
class RateWindow {
 public:
  explicit RateWindow(std::uint32_t per_second = 240)
      : limit_(per_second), accepted_(per_second > 0 ? per_second : 1) {}
  bool allow(std::int64_t now_us);
  // True at most once a second, when allow() has refused something since the last report.
  bool report_due(std::int64_t now_us);

 private:
  std::uint32_t limit_;
  std::vector<std::int64_t> accepted_;  // ring: the last limit_ accepted times
  std::size_t next_ = 0;                // the oldest (once full), overwritten next
  std::size_t count_ = 0;
  bool refused_ = false;  // since the last report
  std::int64_t last_report_us_ = std::numeric_limits<std::int64_t>::min();  // none yet
};

// SPEC.md section 6: more than `budget` non-fatal errors within `window_us` closes the session;
// at most `replies_per_second` error messages are sent.
class ErrorBudget {
 public:
  explicit ErrorBudget(int budget = 10, std::int64_t window_us = 10'000'000, int replies_per_second = 10)
      : budget_(budget), window_us_(window_us),
        reply_window_(static_cast<std::uint32_t>(replies_per_second > 0 ? replies_per_second : 1)) {}
  // Records one error; returns true when the budget is now exhausted (close the session).
  bool add(std::int64_t now_us);
  // True when an `error` reply may be sent now (and counts it).
  bool may_reply(std::int64_t now_us);

 private:
  int budget_;
  std::int64_t window_us_;
  std::deque<std::int64_t> errors_;
  RateWindow reply_window_;
};

// The rate one frame is planned for when one render thread serves several sessions.
// `demand_fps` is the sum of the target rates of the sessions that want frames now (the moving
// ones, and this one): planned at their sum, their frames together fit the thread's time, where
// each planned at its own rate would fill it alone and the sessions would share out one
// session's rate. Never below the session's own target (one session: its own). A refined frame
// (the camera stopped) gets twice the budget: half that rate, at least 1 frame/s; a moving one
// at least 0.1. A rate that is not a positive number counts as none.
double planned_fps(double own_fps, double demand_fps, bool refined);

}  // namespace canopy::stream
