// First GL-tier test: a headless EGL context renders one triangle into an FBO and reads it back.
#include "gl/context.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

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

TEST(ContextGL, RendersTriangleIntoFbo) {
  auto ctx = Context::create();
  ASSERT_TRUE(ctx) << ctx.error();
  constexpr int W = 64, H = 48;
  Framebuffer fb(W, H);
  ASSERT_TRUE(fb.complete());
  std::string err;
  GLuint prog = build_program(kVertex, kFragment, err);
  ASSERT_NE(prog, 0u) << err;
  GLuint vao = 0;
  glCreateVertexArrays(1, &vao);

  fb.bind();
  glClearColor(0.0f, 0.0f, 1.0f, 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glUseProgram(prog);
  glBindVertexArray(vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);

  std::vector<uint8_t> px(W * H * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, W, H, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  ASSERT_EQ(glGetError(), static_cast<GLenum>(GL_NO_ERROR));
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
  glDeleteVertexArrays(1, &vao);
  glDeleteProgram(prog);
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
