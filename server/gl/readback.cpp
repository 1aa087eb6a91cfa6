#include "readback.hpp"

#include <cstring>

namespace canopy::gl {
namespace {

void copy_flipped(const uint8_t* src, int w, int h, image::Image& out) {
  out.width = w;
  out.height = h;
  out.pixels.resize(size_t(w) * h * 4);
  const size_t stride = size_t(w) * 4;
  for (int y = 0; y < h; ++y) std::memcpy(out.row(y), src + size_t(h - 1 - y) * stride, stride);
}

}  // namespace

Readback::~Readback() {
  for (Slot& s : slots_) {
    if (s.fence) glDeleteSync(s.fence);
    if (s.pbo) glDeleteBuffers(1, &s.pbo);
  }
}

bool Readback::start(const Framebuffer& fb) {
  if (pending_ == 2) return false;
  Slot& s = slots_[next_];
  const size_t bytes = size_t(fb.width()) * fb.height() * 4;
  if (bytes > s.capacity) {
    if (s.pbo) glDeleteBuffers(1, &s.pbo);
    glCreateBuffers(1, &s.pbo);
    glNamedBufferStorage(s.pbo, GLsizeiptr(bytes), nullptr, GL_MAP_READ_BIT);
    s.capacity = bytes;
  }
  s.width = fb.width();
  s.height = fb.height();
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fb.fbo());
  glBindBuffer(GL_PIXEL_PACK_BUFFER, s.pbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, s.width, s.height, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  s.fence = glFenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0);
  glFlush();
  next_ = (next_ + 1) % 2;
  ++pending_;
  return true;
}

bool Readback::finish(image::Image& out) {
  if (pending_ == 0) return false;
  Slot& s = slots_[(next_ - pending_ + 2) % 2];
  glClientWaitSync(s.fence, GL_SYNC_FLUSH_COMMANDS_BIT, GLuint64(5'000'000'000));
  glDeleteSync(s.fence);
  s.fence = nullptr;
  const size_t bytes = size_t(s.width) * s.height * 4;
  const void* p = glMapNamedBufferRange(s.pbo, 0, GLsizeiptr(bytes), GL_MAP_READ_BIT);
  if (p) copy_flipped(static_cast<const uint8_t*>(p), s.width, s.height, out);
  glUnmapNamedBuffer(s.pbo);
  --pending_;
  return p != nullptr;
}

void Readback::read_now(const Framebuffer& fb, image::Image& out) {
  image::Image raw;
  read_gl_order(fb, raw);
  copy_flipped(raw.pixels.data(), raw.width, raw.height, out);
}

void Readback::read_gl_order(const Framebuffer& fb, image::Image& out) {
  out.width = fb.width();
  out.height = fb.height();
  out.pixels.resize(size_t(out.width) * out.height * 4);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, fb.fbo());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, out.width, out.height, GL_RGBA, GL_UNSIGNED_BYTE, out.pixels.data());
}

}  // namespace canopy::gl
