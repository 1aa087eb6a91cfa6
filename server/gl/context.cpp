#include "context.hpp"

#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#if defined(__SANITIZE_ADDRESS__)
#include <dlfcn.h>
#include <link.h>
#endif

namespace canopy::gl {
namespace {

// EGL displays are process-wide and eglTerminate is not counted: terminating a display while
// another thread's context still uses it breaks that context's EGL calls. So the contexts on
// one display are counted here, and the last one to go terminates it. Creation is serialised
// by the same lock. Never destroyed: a Context may be released during static destruction.
std::mutex& display_mutex() {
  static auto* mu = new std::mutex;
  return *mu;
}
struct DisplayUse {
  int contexts = 0;
  bool software = false;  // its renderer is llvmpipe (or another software one)
};
std::map<EGLDisplay, DisplayUse>& display_users() {  // under display_mutex()
  static auto* users = new std::map<EGLDisplay, DisplayUse>;
  return *users;
}

bool has_extension(const char* list, const char* name) {
  if (!list) return false;
  const size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n) {
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  }
  return false;
}

void GLAPIENTRY debug_callback(GLenum, GLenum type, GLuint, GLenum severity, GLsizei,
                               const GLchar* message, const void*) {
  if (severity == GL_DEBUG_SEVERITY_NOTIFICATION) return;
  std::fprintf(stderr, "GL debug%s: %s\n", type == GL_DEBUG_TYPE_ERROR ? " ERROR" : "", message);
}

#if defined(__SANITIZE_ADDRESS__)
// Address-sanitizer builds only: keep every library loaded now (the GL driver among them) mapped
// until exit. eglTerminate unloads Mesa's driver, and the few blocks it still holds then have no
// mapped referrer: LeakSanitizer reports them with stacks into unmapped code, which no
// suppression can name without also hiding our own leaks. Pinned, they stay reachable from the
// driver's globals, and anything the driver allocated is named for tests/sanitizers/lsan.supp.
void pin_loaded_libraries() {
  std::vector<std::string> names;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* out) {
        if (info->dlpi_name && info->dlpi_name[0])
          static_cast<std::vector<std::string>*>(out)->emplace_back(info->dlpi_name);
        return 0;
      },
      &names);
  // Outside the iteration, which holds the loader's lock. The handles stay open on purpose.
  for (const std::string& n : names) dlopen(n.c_str(), RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
}
#endif

// A hardware EGL device, or (allow_software) any device; EGL_NO_DISPLAY if none.
EGLDisplay device_display(bool allow_software) {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!has_extension(client, "EGL_EXT_device_enumeration") &&
      !has_extension(client, "EGL_EXT_device_base"))
    return EGL_NO_DISPLAY;
  if (!has_extension(client, "EGL_EXT_platform_device")) return EGL_NO_DISPLAY;
  EGLint count = 0;
  if (!eglQueryDevicesEXT(0, nullptr, &count) || count <= 0) return EGL_NO_DISPLAY;
  std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
  eglQueryDevicesEXT(count, devices.data(), &count);
  EGLDeviceEXT software = EGL_NO_DEVICE_EXT;
  for (EGLDeviceEXT dev : devices) {
    const char* ext = eglQueryDeviceStringEXT(dev, EGL_EXTENSIONS);
    if (has_extension(ext, "EGL_MESA_device_software")) {
      if (software == EGL_NO_DEVICE_EXT) software = dev;
      continue;
    }
    EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, dev, nullptr);
    if (d != EGL_NO_DISPLAY) return d;
  }
  if (allow_software && software != EGL_NO_DEVICE_EXT)
    return eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, software, nullptr);
  return EGL_NO_DISPLAY;
}

EGLDisplay surfaceless_display() {
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (!has_extension(client, "EGL_MESA_platform_surfaceless")) return EGL_NO_DISPLAY;
  return eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
}

struct Attempt {
  Platform platform;
  EGLDisplay display;
};

std::vector<Attempt> candidates(Platform wanted) {
  std::vector<Attempt> out;
  switch (wanted) {
    case Platform::Device:
      out.push_back({Platform::Device, device_display(true)});
      break;
    case Platform::Surfaceless:
      out.push_back({Platform::Surfaceless, surfaceless_display()});
      break;
    case Platform::Auto:
      out.push_back({Platform::Device, device_display(false)});
      out.push_back({Platform::Surfaceless, surfaceless_display()});
      out.push_back({Platform::Auto, eglGetDisplay(EGL_DEFAULT_DISPLAY)});
      break;
  }
  return out;
}

// Initialise `display` and create a current GL 4.5 core context; empty string on success.
std::string make_context(EGLDisplay display, bool debug, EGLContext& out) {
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) return "eglInitialize failed";
  const char* ext = eglQueryString(display, EGL_EXTENSIONS);
  if (!has_extension(ext, "EGL_KHR_surfaceless_context"))
    return "display lacks EGL_KHR_surfaceless_context";
  if (!eglBindAPI(EGL_OPENGL_API)) return "eglBindAPI(EGL_OPENGL_API) failed";
  EGLConfig config = nullptr;
  const bool no_config = has_extension(ext, "EGL_KHR_no_config_context");
  if (!no_config) {
    const EGLint attrs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0, EGL_NONE};
    EGLint n = 0;
    if (!eglChooseConfig(display, attrs, &config, 1, &n) || n < 1) return "no EGL config";
  }
  const EGLint ctx_attrs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                              EGL_CONTEXT_OPENGL_PROFILE_MASK,
                              EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_CONTEXT_OPENGL_DEBUG,
                              debug ? EGL_TRUE : EGL_FALSE, EGL_NONE};
  out = eglCreateContext(display, no_config ? EGL_NO_CONFIG_KHR : config, EGL_NO_CONTEXT,
                         ctx_attrs);
  if (out == EGL_NO_CONTEXT) return "eglCreateContext(GL 4.5 core) failed";
  if (!eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, out)) {
    eglDestroyContext(display, out);
    out = EGL_NO_CONTEXT;
    return "eglMakeCurrent failed";
  }
  return {};
}

}  // namespace

bool parse_platform(const std::string& text, Platform& out) {
  if (text == "auto") out = Platform::Auto;
  else if (text == "device") out = Platform::Device;
  else if (text == "surfaceless") out = Platform::Surfaceless;
  else return false;
  return true;
}

const char* platform_name(Platform p) {
  switch (p) {
    case Platform::Device: return "EGL device";
    case Platform::Surfaceless: return "EGL surfaceless (Mesa)";
    case Platform::Auto: break;
  }
  return "EGL default display";
}

Result<Context> Context::create(const ContextOptions& options) {
  std::lock_guard lock(display_mutex());
  std::vector<Attempt> tries = candidates(options.platform);
  auto& users = display_users();
  if (options.own_display && !users.empty() &&
      std::all_of(users.begin(), users.end(), [](const auto& u) { return u.second.software; })) {
    // Mesa's other display, its software device, before the default display; then the
    // displays no live context uses first (a hardware display in use is shared instead).
    if (options.platform == Platform::Auto) {
      const auto default_display = std::find_if(tries.begin(), tries.end(), [](const Attempt& a) {
        return a.platform == Platform::Auto;
      });
      tries.insert(default_display, Attempt{Platform::Device, device_display(true)});
    }
    std::stable_partition(tries.begin(), tries.end(),
                          [&](const Attempt& a) { return users.count(a.display) == 0; });
  }
  std::string errors;
  for (const Attempt& a : tries) {
    if (a.display == EGL_NO_DISPLAY) {
      errors += std::string(errors.empty() ? "" : "; ") + platform_name(a.platform) +
                ": not available";
      continue;
    }
    EGLContext egl_ctx = EGL_NO_CONTEXT;
    const std::string err = make_context(a.display, options.debug, egl_ctx);
    if (!err.empty()) {
      errors += std::string(errors.empty() ? "" : "; ") + platform_name(a.platform) + ": " + err;
      if (users.count(a.display) == 0) eglTerminate(a.display);
      continue;
    }
#if defined(__SANITIZE_ADDRESS__)
    pin_loaded_libraries();
#endif
    Context c;
    c.display_ = a.display;
    c.context_ = egl_ctx;
    c.info_.platform = a.platform;
    const char* vendor = eglQueryString(a.display, EGL_VENDOR);
    c.info_.egl_vendor = vendor ? vendor : "";
    c.info_.renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    c.info_.version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    const std::string& r = c.info_.renderer;
    c.info_.software = r.find("llvmpipe") != std::string::npos ||
                       r.find("softpipe") != std::string::npos ||
                       r.find("SWR") != std::string::npos;
    DisplayUse& use = users[a.display];
    ++use.contexts;
    use.software = c.info_.software;
    c.info_.timer_queries = epoxy_gl_version() >= 33 || epoxy_has_gl_extension("GL_ARB_timer_query");
    if (options.debug && epoxy_gl_version() >= 43) {
      glEnable(GL_DEBUG_OUTPUT);
      glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
      glDebugMessageCallback(debug_callback, nullptr);
    }
    return c;
  }
  return Result<Context>::failure("no headless OpenGL 4.5 context: " + errors);
}

Context::Context(Context&& o) noexcept
    : display_(o.display_), context_(o.context_), info_(std::move(o.info_)) {
  o.display_ = o.context_ = nullptr;
}

Context& Context::operator=(Context&& o) noexcept {
  if (this != &o) {
    release();
    display_ = o.display_;
    context_ = o.context_;
    info_ = std::move(o.info_);
    o.display_ = o.context_ = nullptr;
  }
  return *this;
}

Context::~Context() { release(); }

void Context::release() {
  if (!display_) return;
  eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  if (context_) eglDestroyContext(display_, context_);
  {
    std::lock_guard lock(display_mutex());
    auto& users = display_users();
    const auto it = users.find(display_);
    if (it == users.end() || --it->second.contexts <= 0) {
      if (it != users.end()) users.erase(it);
      eglTerminate(display_);
    }
  }
  display_ = context_ = nullptr;
}

std::string Context::describe() const {
  return "GL: " + info_.renderer + " (" + info_.version + ") via " + platform_name(info_.platform);
}

}  // namespace canopy::gl
