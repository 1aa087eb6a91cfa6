// canopy::stream::Session and Hub — the state one viewer shares between the server's threads.
//
// OWNERSHIP (who touches what; every field below `mu` only with `mu` held)
//   - lws service thread: creates the Session at `hello`, writes camera/settings, acks, takes
//     the outbox frame in the WRITEABLE callback, marks `closed` when the socket closes.
//   - render thread: reads camera/settings, asks the Pacer what to draw, writes render stats.
//     With several render threads each session is drawn by one of them only (`render_thread`,
//     set once by RenderLoop when a thread first sees it); the others skip it.
//   - encoder threads: put the encoded frame into `outbox` (newest only) and wake the service
//     thread through Hub::post_writable() + the wake callback (lws_cancel_service()).
//   The Session lives in a shared_ptr: whichever thread drops the last reference frees it, so
//   a frame finishing encoding after its client left is simply discarded.
// DOES NOT
//   Hold any lws or GL object.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "protocol/protocol.hpp"
#include "stream/pacing.hpp"

namespace canopy::stream {

inline constexpr std::size_t kWirePad = 16;  // >= LWS_PRE (checked in server.cpp)

// One encoded frame waiting for the socket: kWirePad bytes, then 48 header bytes, then JPEG.
struct EncodedFrame {
  std::vector<std::uint8_t> bytes;
  protocol::FrameHeader header;  // frame_id and send_us are filled in when it is written
  std::uint64_t render_no = 0;   // order of rendering, so a late encode never replaces a newer one
  double render_ms = 0, encode_ms = 0;
};

// Per-window statistics for the 1 Hz `stats` message (reset by the service thread).
struct StatsWindow {
  std::uint64_t frames = 0;
  double render_ms_sum = 0, encode_ms_sum = 0;
  std::vector<double> latency_ms;  // bounded (kMaxLatencySamples)
  std::uint32_t impostors_rendered = 0;
};
inline constexpr std::size_t kMaxLatencySamples = 2048;

struct Session {
  explicit Session(std::uint64_t session_id, const PacerConfig& pc) : id(session_id), pacer(pc) {}
  const std::uint64_t id;

  std::mutex mu;
  // -- service thread writes, render thread reads
  protocol::CameraPose pose;
  std::uint32_t camera_seq = 0;
  std::uint64_t camera_recv_us = 0;  // when the echoed camera (or hello) arrived
  double camera_t_ms = 0.0;          // its client time (`t`; 0: none given, or the spawn)
  protocol::EffectiveSettings settings;
  int moving_quality = 60;
  Pacer pacer;
  bool closed = false;
  // -- encoder threads write, service thread takes
  std::optional<EncodedFrame> outbox;
  std::uint64_t last_sent_render_no = 0;
  std::uint64_t frames_dropped = 0;
  // -- render thread writes, service thread reads (stats)
  int render_thread = -1;  // the render thread that draws this session (-1: none chosen yet)
  std::uint64_t render_no = 0;
  std::uint32_t impostors_displayed = 0;
  double scene_quality = 0.0, failure_rate = 0.0;
  StatsWindow window;
};

// The list of live sessions plus the render threads' wake-up, and the ids whose outbox has a
// frame for the service thread. All methods are thread-safe.
class Hub {
 public:
  void add(std::shared_ptr<Session> s);
  void remove(std::uint64_t id);  // marks it closed and forgets it
  std::vector<std::shared_ptr<Session>> snapshot() const;
  std::size_t size() const;

  void notify_render();  // something changed (camera, ack, settings, sessions, stop)
  // Render thread: waits until notified or `deadline_us` (monotonic µs of stream::now_us()).
  // `seen` is the waiter's own count of the notifications it has seen (start it at 0): a
  // notification since the waiter's last wait returns at once, and one notification wakes every
  // render thread, each with its own count.
  void wait_render(std::int64_t deadline_us, std::uint64_t& seen);

  void set_wake(std::function<void()> wake);  // called (any thread) after post_writable
  void post_writable(std::uint64_t id);
  std::vector<std::uint64_t> take_writable();

 private:
  mutable std::mutex mu_;
  std::vector<std::shared_ptr<Session>> sessions_;
  std::condition_variable cv_;
  std::uint64_t pokes_ = 0;  // notifications so far
  std::vector<std::uint64_t> writable_;
  std::function<void()> wake_;
};

// Monotonic microseconds since the first call (the protocol's "server_start" epoch).
std::int64_t now_us();

}  // namespace canopy::stream
