// First GL-tier test: a headless EGL context renders one triangle into an FBO and reads it back.
#include <epoxy/egl.h>
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "gl/context.hpp"
#include "gl/shader.hpp"

namespace canopy::gl {
namespace {

constexpr const char* kVertex = R"(#version 450 core
const vec2 kPos[3] = vec2[](vec2(-0.8, -0.8), vec2(0.8, -0.8), vec2(0.0, 0.8));
void main() { gl_Position = vec4(kPos[gl_VertexID], 0.0, 1.0); })";

constexpr const char* kFragment = R"(#version 450 core
out vec4 colour;
void main() { colour = vec4(1.0, 0.5, 0.0, 1.0); })";

TEST(ContextGL, CreatesGL45CoreHeadless) {
  auto ctx = Context::create();
  ASSERT_TRUE(ctx) << ctx.error();
  EXPECT_FALSE(ctx->info().renderer.empty());
  EXPECT_GE(epoxy_gl_version(), 45) << ctx->describe();
  GLint profile = 0;
  glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
  EXPECT_TRUE(profile & GL_CONTEXT_CORE_PROFILE_BIT);
}

// Draws the triangle into a fresh W x H framebuffer of the current context and reads it back
// (RGBA, bottom row first); empty, with `why`, on a failure.
std::vector<uint8_t> triangle_pixels(int W, int H, std::string& why) {
  Framebuffer fb(W, H);
  if (!fb.complete()) return why = "framebuffer incomplete", std::vector<uint8_t>{};
  GLuint prog = build_program(kVertex, kFragment, why);
  if (prog == 0) return {};
  GLuint vao = 0;
  glCreateVertexArrays(1, &vao);
  fb.bind();
  glClearColor(0.0f, 0.0f, 1.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glUseProgram(prog);
  glBindVertexArray(vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  std::vector<uint8_t> px(static_cast<size_t>(W) * H * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, W, H, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  const GLenum gl_error = glGetError();
  glDeleteVertexArrays(1, &vao);
  glDeleteProgram(prog);
  if (gl_error != GL_NO_ERROR)
    return why = "GL error " + std::to_string(gl_error), std::vector<uint8_t>{};
  return px;
}

TEST(ContextGL, RendersTriangleIntoFbo) {
  auto ctx = Context::create();
  ASSERT_TRUE(ctx) << ctx.error();
  constexpr int W = 64, H = 48;
  std::string err;
  const std::vector<uint8_t> px = triangle_pixels(W, H, err);
  ASSERT_EQ(px.size(), static_cast<size_t>(W * H * 4)) << err;
  auto at = [&](int x, int y) {
    const uint8_t* p = &px[(static_cast<size_t>(y) * W + x) * 4];
    return std::array<int, 4>{p[0], p[1], p[2], p[3]};
  };
  // Centre is inside the triangle: orange (0.5 -> 127 or 128 depending on rounding).
  auto c = at(W / 2, H / 2);
  EXPECT_EQ(c[0], 255);
  EXPECT_NEAR(c[1], 128, 1);
  EXPECT_EQ(c[2], 0);
  // Corners are outside it: the clear colour.
  for (auto [x, y] : {std::pair{0, 0}, {W - 1, 0}, {0, H - 1}, {W - 1, H - 1}}) {
    auto k = at(x, y);
    EXPECT_EQ(k[0], 0) << x << "," << y;
    EXPECT_EQ(k[2], 255) << x << "," << y;
  }
  // Roughly the triangle's area (0.8 * 1.6 / 4 of the clip square = 32 %) is covered.
  int covered = 0;
  for (int i = 0; i < W * H; ++i) covered += px[i * 4] == 255;
  EXPECT_NEAR(covered / double(W * H), 0.32, 0.03);
}

// The triangle drawn in the current context: true when the centre is orange and a corner the
// clear colour.
bool draws_triangle(std::string& why) {
  constexpr int W = 32, H = 32;
  const std::vector<uint8_t> px = triangle_pixels(W, H, why);
  if (px.empty()) return false;
  const uint8_t* centre = &px[(static_cast<size_t>(H / 2) * W + W / 2) * 4];
  if (centre[0] != 255 || centre[2] != 0) return why = "centre not orange", false;
  if (px[0] != 0 || px[2] != 255) return why = "corner not the clear colour", false;
  return true;
}

// The server's render threads: two threads, each with its own context on the same EGL display,
// draw at once; the first one's context goes while the second still draws with its own, which
// must keep working (the display is terminated only with its last context).
TEST(ContextGL, TwoThreadsEachWithItsOwnContext) {
  std::atomic<int> step{0};  // 1: one drew; 2: both drew; 3: a released its context; < 0: failed
  std::string why_a, why_b, why_b_after;
  bool a_ok = false, b_ok = false, b_after_ok = false, display_live = false;
  std::thread a([&] {
    {
      auto ctx = Context::create();
      if (!ctx) {
        why_a = ctx.error();
        step = -100;
        return;
      }
      a_ok = draws_triangle(why_a);
      step.fetch_add(1);
      while (step.load() == 1) std::this_thread::yield();  // until b drew too
    }
    step = 3;  // released
  });
  std::thread b([&] {
    auto ctx = Context::create();
    if (!ctx) {
      why_b = ctx.error();
      step = -100;
      return;
    }
    b_ok = draws_triangle(why_b);
    step.fetch_add(1);
    while (step.load() >= 0 && step.load() < 3) std::this_thread::yield();
    b_after_ok = draws_triangle(why_b_after);
    // Its EGL calls too (GL keeps working in a current context even on a terminated display,
    // but EGL, and with it the context's own release, would not).
    display_live = eglQueryString(eglGetCurrentDisplay(), EGL_VENDOR) != nullptr;
  });
  a.join();
  b.join();
  EXPECT_TRUE(a_ok) << why_a;
  EXPECT_TRUE(b_ok) << why_b;
  EXPECT_TRUE(b_after_ok) << "after the other context was released: " << why_b_after;
  EXPECT_TRUE(display_live) << "the EGL display was terminated under a live context";
  // And a context made afterwards still works.
  auto again = Context::create();
  ASSERT_TRUE(again) << again.error();
  std::string why;
  EXPECT_TRUE(draws_triangle(why)) << why;
}

// own_display: on llvmpipe a second context gets the other of Mesa's displays (the software EGL
// device beside surfaceless), with rasteriser threads of its own; both draw.
TEST(ContextGL, OwnDisplayGivesASoftwareRendererASecondDisplay) {
  EGLDisplay displays[2] = {EGL_NO_DISPLAY, EGL_NO_DISPLAY};
  bool software[2] = {false, false}, drew[2] = {false, false};
  std::string why[2];
  std::atomic<int> made{0};
  auto run = [&](int i) {
    auto ctx = Context::create({.platform = Platform::Auto, .own_display = true});
    if (!ctx) {
      why[i] = ctx.error();
      made = -100;
      return;
    }
    displays[i] = eglGetCurrentDisplay();
    software[i] = ctx->info().software;
    drew[i] = draws_triangle(why[i]);
    made.fetch_add(1);
    while (made.load() >= 0 && made.load() < 2) std::this_thread::yield();  // both alive at once
  };
  std::thread a(run, 0), b(run, 1);
  a.join();
  b.join();
  ASSERT_TRUE(drew[0]) << why[0];
  ASSERT_TRUE(drew[1]) << why[1];
  if (software[0] && software[1]) {
    EXPECT_NE(displays[0], displays[1])
        << "two llvmpipe contexts on one display share its rasterisers";
  } else {
    GTEST_SKIP() << "a hardware renderer: its contexts may share one display";
  }
}

TEST(ContextGL, ExplicitPlatformsAndParsing) {
  Platform p{};
  EXPECT_TRUE(parse_platform("surfaceless", p));
  EXPECT_EQ(p, Platform::Surfaceless);
  EXPECT_FALSE(parse_platform("vulkan", p));
  // Here (Mesa) surfaceless must work; the device platform must either work or say why.
  auto s = Context::create({.platform = Platform::Surfaceless});
  auto d = Context::create({.platform = Platform::Device});
  EXPECT_TRUE(s || d) << (s ? "" : s.error()) << " / " << (d ? "" : d.error());
  if (!d) {
    EXPECT_FALSE(d.error().empty());
  }
}

}  // namespace
}  // namespace canopy::gl
