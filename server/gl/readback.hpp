// canopy::gl::Readback — pixels from an FBO to memory without stalling on the frame just drawn.
// Two pixel-buffer objects: start(fb) queues an asynchronous glReadPixels into one; finish()
// maps the other (the previous frame's), so the CPU copies frame N-1 while the GPU draws N.
// read_now() is the synchronous path (reference frames, tests). Rows come out top first,
// except from read_gl_order(): the server's path, for an encoder that takes bottom-up rows
// (TurboJPEG), so the render thread copies no rows.
// Render thread only.
#pragma once

#include <epoxy/gl.h>

#include "gl/shader.hpp"
#include "image/image.hpp"

namespace canopy::gl {

class Readback {
 public:
  Readback() = default;
  Readback(const Readback&) = delete;
  Readback& operator=(const Readback&) = delete;
  ~Readback();

  // Queues a read of `fb`'s colour attachment. Returns false (nothing queued) if both PBOs are
  // still pending: call finish() first.
  bool start(const Framebuffer& fb);
  // Copies the oldest pending read into `out` (blocks only if the GPU has not finished it).
  // Returns false when nothing is pending.
  bool finish(image::Image& out);
  int pending() const { return pending_; }

  static void read_now(const Framebuffer& fb, image::Image& out);
  // As read_now, but rows stay in GL order, BOTTOM row first (not image::Image's usual order).
  static void read_gl_order(const Framebuffer& fb, image::Image& out);

 private:
  struct Slot {
    GLuint pbo = 0;
    GLsync fence = nullptr;
    int width = 0, height = 0;
    size_t capacity = 0;
  };
  Slot slots_[2];
  int next_ = 0;     // slot the next start() writes
  int pending_ = 0;  // reads queued, oldest at (next_ - pending_) mod 2
};

}  // namespace canopy::gl
