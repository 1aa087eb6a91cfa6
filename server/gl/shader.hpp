// canopy::gl shaders and small RAII helpers. Render thread only (the context's thread).
#pragma once

#include <epoxy/gl.h>

#include <string>

namespace canopy::gl {

// Compiles + links a vertex/fragment program. On failure returns 0 and fills `error` with the
// driver's log; never throws.
GLuint build_program(const char* vertex_src, const char* fragment_src, std::string& error);

// A colour (RGBA8) + depth FBO of a fixed size.
class Framebuffer {
 public:
  Framebuffer() = default;
  Framebuffer(int width, int height);
  Framebuffer(Framebuffer&&) noexcept;
  Framebuffer& operator=(Framebuffer&&) noexcept;
  Framebuffer(const Framebuffer&) = delete;
  Framebuffer& operator=(const Framebuffer&) = delete;
  ~Framebuffer();

  bool complete() const;
  void bind() const;  // binds for drawing and sets the viewport
  GLuint fbo() const { return fbo_; }
  GLuint color() const { return color_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  void release();
  GLuint fbo_ = 0, color_ = 0, depth_ = 0;
  int width_ = 0, height_ = 0;
};

}  // namespace canopy::gl
