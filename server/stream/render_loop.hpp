// canopy::stream::RenderLoop — the render thread (GL context + engine) and the JPEG encoder pool.
//
// THREADS AND OWNERSHIP
//   - render thread (one): creates the GL context, the Engine, one engine::View per session and
//     one gl::Framebuffer per distinct frame size; all of them live and die on this thread.
//     It serves sessions by deadline (earliest Pacer due time first), reads the pixels back
//     synchronously and hands the RGBA image to the encoder queue. Its only waits: for the
//     next due frame (Hub::wait_render) and, at a moving frame's late latch, for a camera due
//     within latch_wait_ms (never past another session's due frame, and not in a frame that
//     started behind its schedule).
//   - encoder threads (`encoder_threads`, default 2): each owns a codec::JpegEncoder; they
//     encode, put the frame into the session's outbox (newest only) and post the session to
//     the Hub, which wakes the lws service thread (lws_cancel_service()).
//   The queue between them is bounded by flow control: a session has at most
//   max_in_flight frames in the pipeline, so memory never grows with a slow client.
// USAGE
//   RenderLoop loop(forest, impostor_cfg, hub, metrics, {.platform = gl::Platform::Auto});
//   if (!loop.start(err)) die(err);     // blocks until the GL context and engine are ready
//   ... loop.stop();                    // joins every thread (also done by the destructor)
// DOES NOT
//   Touch sockets or lws, parse messages, or decide protocol errors.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "engine/forest.hpp"
#include "gl/context.hpp"
#include "image/image.hpp"
#include "impostor/config.hpp"
#include "stream/http_util.hpp"
#include "stream/session.hpp"

namespace canopy::stream {

struct RenderConfig {
  gl::Platform platform = gl::Platform::Auto;
  int encoder_threads = 2;
};

class RenderLoop {
 public:
  RenderLoop(const engine::Forest& forest, const impostor::Config& cfg, Hub& hub, ServerMetrics& metrics,
             const RenderConfig& rc);
  ~RenderLoop();
  RenderLoop(const RenderLoop&) = delete;
  RenderLoop& operator=(const RenderLoop&) = delete;

  bool start(std::string& error);
  void stop();
  std::string gl_renderer() const;  // "" until started

 private:
  struct Job {
    std::shared_ptr<Session> session;
    image::Image image;  // rows bottom first, as GL keeps them (the encoder flips for free)
    int quality = 80;
    protocol::FrameHeader header;
    std::uint64_t render_no = 0;
    double render_ms = 0;
  };
  void render_main();
  void encode_main();
  // The late latch of a moving frame: waits (at most until other_due, another session's frame)
  // for a camera the session's Pacer says is due (Pacer::latch_wait_until).
  void wait_for_due_camera(Session& s, std::int64_t other_due);
  void push_job(Job job);
  void deliver(Job& job, EncodedFrame frame);

  const engine::Forest& forest_;
  impostor::Config cfg_;
  Hub& hub_;
  ServerMetrics& metrics_;
  RenderConfig rc_;

  std::atomic<bool> stop_{false};
  std::thread render_thread_;
  std::vector<std::thread> encoders_;

  mutable std::mutex state_mu_;  // guards the start handshake and gl_renderer_
  std::condition_variable state_cv_;
  int state_ = 0;  // 0 starting, 1 ready, -1 failed
  std::string start_error_, gl_renderer_;

  std::mutex job_mu_;
  std::condition_variable job_cv_;
  std::deque<Job> jobs_;
};

}  // namespace canopy::stream
