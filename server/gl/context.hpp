// canopy::gl::Context — a headless OpenGL 4.5 core context through EGL, no window.
//
// PURPOSE
//   Owns one EGL display + context and makes it current on the calling thread. Every frame is
//   drawn into FBOs (see framebuffer.hpp); there is no default framebuffer to draw to.
//
// USAGE
//   auto ctx = canopy::gl::Context::create({.platform = Platform::Auto});
//   if (!ctx) { fprintf(stderr, "%s\n", ctx.error().c_str()); return 1; }
//   ctx->info().renderer   // "llvmpipe (LLVM 15.0.6, 256 bits)" or the GPU's name
//
//   Platform::Auto tries, in order: the EGL device platform on a hardware device (NVIDIA/EGL),
//   EGL_PLATFORM_SURFACELESS_MESA (Mesa, llvmpipe here), then the default display.
//   Platform::Device and Platform::Surfaceless try only that one (Device also takes Mesa's
//   software device when no hardware device exists).
//   In address-sanitizer builds create() also pins every library loaded by then (the GL driver
//   among them) until exit, so that LeakSanitizer can attribute what the driver still holds.
//
// DOES NOT
//   Create windows or surfaces, load GL functions for other threads' contexts, or share objects
//   between contexts. GL functions come from libepoxy, which resolves them per current context.
//
// THREADING
//   create() makes the context current on the calling thread; use it (and destroy it) on that
//   thread only — the render thread. Context is move-only. Several threads may each create and
//   own a context at once (the server's render threads): the contexts on one EGL display are
//   counted, and only the last one released terminates the display.
#pragma once

#include <memory>
#include <string>
#include <variant>

namespace canopy::gl {

enum class Platform { Auto, Device, Surfaceless };

// Parses "auto" | "device" | "surfaceless"; false on anything else.
bool parse_platform(const std::string& text, Platform& out);
const char* platform_name(Platform p);

struct ContextOptions {
  Platform platform = Platform::Auto;
  // Prefer an EGL display no other live Context uses, where every display in use is a software
  // renderer: Mesa's llvmpipe has one pool of rasteriser threads per display, shared by all of
  // its contexts, so a second render thread gains only on a display of its own. Mesa offers two
  // (surfaceless and the software EGL device, which Auto then also tries); past that, and on a
  // hardware display, contexts share one.
  bool own_display = false;
#ifdef CANOPY_GL_DEBUG
  bool debug = true;   // KHR_debug output to stderr: on by default in debug builds
#else
  bool debug = false;
#endif
};

struct ContextInfo {
  Platform platform = Platform::Auto;  // the one actually used
  std::string egl_vendor;
  std::string renderer;                // GL_RENDERER
  std::string version;                 // GL_VERSION
  bool software = false;               // llvmpipe / softpipe / swrast
  bool timer_queries = false;          // GL_ARB_timer_query usable
};

template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}                       // NOLINT: implicit on purpose
  static Result failure(std::string msg) { Result r; r.v_ = std::move(msg); return r; }
  explicit operator bool() const { return std::holds_alternative<T>(v_); }
  T* operator->() { return &std::get<T>(v_); }
  T& operator*() { return std::get<T>(v_); }
  const std::string& error() const { return std::get<std::string>(v_); }

 private:
  Result() = default;
  std::variant<std::string, T> v_;
};

class Context {
 public:
  static Result<Context> create(const ContextOptions& options = {});

  Context(Context&&) noexcept;
  Context& operator=(Context&&) noexcept;
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  ~Context();

  const ContextInfo& info() const { return info_; }
  // One line for logs: "GL: <renderer> (<version>) via <platform>".
  std::string describe() const;

 private:
  Context() = default;
  void release();

  void* display_ = nullptr;  // EGLDisplay
  void* context_ = nullptr;  // EGLContext
  ContextInfo info_;
};

}  // namespace canopy::gl
