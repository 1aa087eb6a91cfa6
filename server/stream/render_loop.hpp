// canopy::stream::RenderLoop — the render threads (GL context + engine each) and the JPEG
// encoder pool.
//
// THREADS AND OWNERSHIP
//   - render threads (`render_threads`, default 1): each creates its own GL context (on an EGL
//     display of its own where the renderer is llvmpipe: gl::ContextOptions::own_display),
//     Engine (with its own impostor cache and atlas of `impostors.cache_mb` each: the server
//     holds render_threads times the budget), one engine::View per session it draws and one
//     gl::Framebuffer per distinct frame size; all of them live and die on that thread. A
//     session is drawn by one thread only, chosen when a thread first sees it (the one with
//     fewest live sessions), so its view, planner state and cached impostors stay with it;
//     when viewers leave so that a thread has two or more sessions above another, it hands one
//     over between its frames (the session starts over there: a new view, impostors re-baked).
//     Each thread serves its sessions by deadline (earliest Pacer due time first), plans each
//     frame for the rate its own moving sessions want together, reads the pixels back
//     synchronously and hands the RGBA image to the encoder queue. Its only waits: for the
//     next due frame (Hub::wait_render) and, at a moving frame's late latch, for a camera due
//     within latch_wait_ms (never past another of its sessions' due frames, and not in a frame
//     that started behind its schedule). Several threads pay on a software renderer, where one
//     thread's submission leaves llvmpipe's rasteriser threads waiting (docs/results.md,
//     "Capacity"); the Forest is shared read-only.
//   - encoder threads (`encoder_threads`, default 2): each owns a codec::JpegEncoder; they
//     encode, put the frame into the session's outbox (newest only) and post the session to
//     the Hub, which wakes the lws service thread (lws_cancel_service()).
//   The queue between them is bounded by flow control: a session has at most
//   max_in_flight frames in the pipeline, so memory never grows with a slow client.
// USAGE
//   RenderLoop loop(forest, impostor_cfg, hub, metrics, {.platform = gl::Platform::Auto});
//   if (!loop.start(err)) die(err);     // blocks until every GL context and engine is ready
//   ... loop.stop();                    // joins every thread (also done by the destructor)
// DOES NOT
//   Touch sockets or lws, parse messages, or decide protocol errors; share impostors between
//   render threads (each bakes its own).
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
  int render_threads = 1;  // GL contexts, each on its own thread with its own engine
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
  void render_main(int index);
  void encode_main();
  // Gives each session no render thread draws yet to the thread with fewest live sessions; and
  // when render thread `index` has two or more sessions more than the least loaded thread, one
  // of its own to that thread (its id appended to `given_away`: the caller drops its view).
  void assign_threads(const std::vector<std::shared_ptr<Session>>& sessions, int index,
                      std::vector<std::uint64_t>& given_away);
  // The late latch of a moving frame: waits (at most until other_due, another session's frame)
  // for a camera the session's Pacer says is due (Pacer::latch_wait_until). `seen`: the render
  // thread's Hub::wait_render count.
  void wait_for_due_camera(Session& s, std::int64_t other_due, std::uint64_t& seen);
  void push_job(Job job);
  void deliver(Job& job, EncodedFrame frame);

  const engine::Forest& forest_;
  impostor::Config cfg_;
  Hub& hub_;
  ServerMetrics& metrics_;
  RenderConfig rc_;

  std::atomic<bool> stop_{false};
  std::vector<std::thread> render_threads_;
  std::vector<std::thread> encoders_;

  mutable std::mutex state_mu_;  // guards the start handshake and gl_renderer_
  std::condition_variable state_cv_;
  int ready_ = 0, failed_ = 0;  // render threads whose engine is up / could not start
  std::string start_error_, gl_renderer_;

  std::mutex assign_mu_;  // one assign_threads at a time

  std::mutex job_mu_;
  std::condition_variable job_cv_;
  std::deque<Job> jobs_;
};

}  // namespace canopy::stream
