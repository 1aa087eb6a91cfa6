// GL-tier tests of the renderer: a reference image of a tiny forest, PBO readback, and impostor
// baking checked against true geometry from the baking viewpoint.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <glm/gtc/matrix_transform.hpp>
#include <numeric>
#include <set>
#include <string>
#include <tuple>

#include "engine/engine.hpp"
#include "engine/forest.hpp"
#include "engine/gpu_forest.hpp"
#include "gl/context.hpp"
#include "gl/impostor_atlas.hpp"
#include "gl/readback.hpp"
#include "gl/renderer.hpp"
#include "gl/timer.hpp"
#include "gl_test_util.hpp"

namespace canopy {
namespace {

// Indices of all of the terrain's tiles (the renderer draws the tiles it is given).
std::vector<uint32_t> every_tile(const gl::GpuTerrain& terrain) {
  std::vector<uint32_t> all(terrain.tiles().size());
  std::iota(all.begin(), all.end(), 0u);
  return all;
}

constexpr const char* kTinyForest = R"({
  "seed": 11,
  "terrain": {"size": [40, 40], "relief": 3, "draw": true},
  "species": [{"name": "t", "preset": "thesis-4k", "seed": 5, "count": 5}]
})";

class RenderGL : public ::testing::Test {
 protected:
  void SetUp() override {
    auto c = gl::Context::create();
    ASSERT_TRUE(c) << c.error();
    ctx_ = std::make_unique<gl::Context>(std::move(*c));
    std::string err;
    forest_ = engine::Forest::from_text(kTinyForest, err);
    ASSERT_TRUE(forest_) << err;
  }
  std::unique_ptr<gl::Context> ctx_;
  std::unique_ptr<engine::Forest> forest_;
};

scene::Camera overview(const engine::Forest& f) {
  scene::Camera cam;
  cam.pos = {0.0f, f.layout().ground(0, 30) + 9.0f, 30.0f};
  cam.yaw = 0;     // toward -Z, the forest's centre
  cam.pitch = -8;
  cam.fov = 60;
  return cam;
}

TEST_F(RenderGL, ReferenceTinyForestTrueGeometry) {
  engine::Engine eng(*forest_);
  std::string err;
  ASSERT_TRUE(eng.init({}, err)) << err;
  engine::View view = eng.make_view();
  gl::Framebuffer fb(160, 120);
  const engine::FrameStats s =
      eng.render(view, {overview(*forest_), engine::Mode::True, 20.0f, 0.0, 0.0f, {}}, fb);
  EXPECT_EQ(s.visible, 5u) << "all five trees are in front of the camera";
  image::Image img;
  gl::Readback::read_now(fb, img);
  // llvmpipe versions differ in rounding and edge rules by a level or two on a few pixels;
  // a wrong transform, colour or missing tree moves the mean by tens of levels.
  EXPECT_TRUE(testing::matches_reference(img, "tiny-forest", {2.0, 30.0}));
}

TEST_F(RenderGL, LateLatchingDrawsTheFrameFromTheRefreshedCamera) {
  // Planned for camera A, refreshed to B (a few degrees of turn later) before drawing: the
  // frame is B's view, not A's; a refresh that declines leaves A's frame as it was.
  engine::Engine eng(*forest_);
  std::string err;
  ASSERT_TRUE(eng.init({}, err)) << err;
  engine::View view = eng.make_view();
  gl::Framebuffer fb(160, 120);
  const scene::Camera a = overview(*forest_);
  scene::Camera b = a;
  b.yaw += 4.0f;
  b.pitch += 2.0f;
  image::Image img_a, img_b, latched, declined;
  const auto draw = [&](const scene::Camera& cam, std::function<bool(scene::Camera&)> refresh,
                        image::Image& out) {
    engine::FrameRequest req{cam, engine::Mode::True, 20.0f, 0.0, 0.0f, std::move(refresh)};
    const engine::FrameStats s = eng.render(view, req, fb);
    gl::Readback::read_now(fb, out);
    return s.camera_refreshed;
  };
  EXPECT_FALSE(draw(a, {}, img_a));
  EXPECT_FALSE(draw(b, {}, img_b));
  int calls = 0;
  EXPECT_TRUE(draw(
      a,
      [&](scene::Camera& c) {
        ++calls;
        c = b;
        return true;
      },
      latched));
  EXPECT_EQ(calls, 1);
  EXPECT_FALSE(draw(
      a, [&](scene::Camera&) { return false; }, declined));
  EXPECT_EQ(declined.pixels, img_a.pixels);
  const double to_b = image::compare(latched, img_b).psnr_db;
  const double to_a = image::compare(latched, img_a).psnr_db;
  EXPECT_GT(to_b, 30.0) << "drawn from B (trees culled by A's frustum may miss at an edge)";
  EXPECT_LT(to_a, to_b - 10.0);
}

TEST_F(RenderGL, PboReadbackEqualsSynchronousRead) {
  engine::Engine eng(*forest_);
  std::string err;
  ASSERT_TRUE(eng.init({}, err)) << err;
  engine::View view = eng.make_view();
  gl::Framebuffer fb(96, 64);
  gl::Readback rb;
  image::Image first, async_img, sync_img;
  eng.render(view, {overview(*forest_), engine::Mode::True, 20.0f, 0.0, 0.0f, {}}, fb);
  gl::Readback::read_now(fb, sync_img);
  ASSERT_TRUE(rb.start(fb));
  ASSERT_TRUE(rb.start(fb));
  EXPECT_FALSE(rb.start(fb)) << "two reads in flight at most";
  ASSERT_TRUE(rb.finish(async_img));
  ASSERT_TRUE(rb.finish(first));
  EXPECT_FALSE(rb.finish(first));
  EXPECT_EQ(async_img.pixels, sync_img.pixels);
  EXPECT_EQ(first.pixels, sync_img.pixels);
  // Rows come out top first: the sky (light blue) is at the top, not the ground.
  EXPECT_GT(sync_img.row(0)[2], 200);
  // The server's path keeps GL's order: the same rows, bottom first.
  image::Image gl_order;
  gl::Readback::read_gl_order(fb, gl_order);
  ASSERT_EQ(gl_order.width, sync_img.width);
  ASSERT_EQ(gl_order.height, sync_img.height);
  for (int y = 0; y < sync_img.height; ++y)
    ASSERT_TRUE(std::equal(sync_img.row(y), sync_img.row(y) + sync_img.width * 4,
                           gl_order.row(sync_img.height - 1 - y)))
        << "row " << y;
}

// Where the tree is: pixels that are not (nearly) the sky colour.
std::vector<bool> coverage(const image::Image& m) {
  const glm::vec3 sky = gl::kSkyColour * 255.0f;
  std::vector<bool> out(m.pixels.size() / 4);
  for (size_t i = 0; i < out.size(); ++i) {
    const uint8_t* p = &m.pixels[i * 4];
    out[i] = std::abs(p[0] - sky.r) > 24 || std::abs(p[1] - sky.g) > 24 || std::abs(p[2] - sky.b) > 24;
  }
  return out;
}

// Pixels of two coverage masks: in the first, in the second, in both and in either.
struct MaskCounts {
  size_t a = 0, b = 0, both = 0, either = 0;
};
MaskCounts count_masks(const std::vector<bool>& a, const std::vector<bool>& b) {
  MaskCounts c;
  for (size_t i = 0; i < a.size(); ++i) {  // masks of one frame size
    c.a += a[i];
    c.b += b[i];
    c.both += a[i] && b[i];
    c.either += a[i] || b[i];
  }
  return c;
}

// Intersection over union of two coverage masks.
double iou(const std::vector<bool>& a, const std::vector<bool>& b, size_t& union_px) {
  const MaskCounts c = count_masks(a, b);
  union_px = c.either;
  return union_px ? double(c.both) / double(union_px) : 0.0;
}

// What the bake tests share: the forest on the GPU, a renderer, an atlas of one layer of 256
// (and 128 squares), and model 0's bounds and hull.
struct BakeRig {
  explicit BakeRig(const engine::Forest& f)
      : gpu(f), b(f.models()[0].tree.bounds), hull(f.models()[0].hull) {}
  bool init(std::string& err) {
    return renderer.init(err) && atlas.init({{128, 256}, 1, 4, 0}, err);
  }
  // A 50 degree camera at `offset` from the centre of instance `inst`, aimed at it.
  scene::Camera camera_on(const gl::InstanceGPU& inst, const glm::vec3& offset) const {
    const glm::vec3 centre(inst.x, inst.y + 0.5f * b.height * inst.scale, inst.z);
    scene::Camera cam;
    cam.pos = centre + offset;
    const glm::vec3 dir = glm::normalize(centre - cam.pos);
    cam.yaw = scene::yaw_toward(dir);
    cam.pitch = scene::pitch_toward(dir);
    cam.fov = 50;
    return cam;
  }
  // Instance 1 baked from `offset` (the cut tests: beside it, above and below its crown).
  struct Baked {
    gl::InstanceGPU inst;
    scene::Camera cam;
    gl::Slot slot;
    gl::BakedQuad q;
  };
  Baked bake_beside(const glm::vec3& offset) {
    Baked k{gpu.instance(1), {}, atlas.allocate(1), {}};
    k.cam = camera_on(k.inst, offset);
    if (k.slot.valid())
      k.q = atlas.bake(renderer, gpu.mesh(0, 0), {k.cam.pos, k.inst, b.radius, b.height, hull},
                       k.slot);
    return k;
  }
  // The quad `d` drawn alone from the baking viewpoint, 200x200.
  image::Image draw_from_bake(const Baked& k, gl::QuadDraw d) {
    gl::Framebuffer fb(200, 200);
    const glm::mat4 view = k.cam.view(), proj = k.cam.projection(1.0f, 0.1f, 500.0f);
    renderer.begin(fb, view, proj);
    atlas.draw(std::span<gl::QuadDraw>(&d, 1), proj * view, k.cam.pos);
    image::Image out;
    gl::Readback::read_now(fb, out);
    return out;
  }
  engine::GpuForest gpu;
  gl::ForestRenderer renderer;
  gl::ImpostorAtlas atlas;
  treegen::Bounds b;
  const std::vector<glm::vec3>& hull;
};

const std::array<glm::vec3, 3> kBesideViews{glm::vec3(14, 3, 18), glm::vec3(-6, 16, 5),
                                            glm::vec3(9, -1, -7)};

// Two drawings of one quad that should give the same frame: other triangles interpolate the
// texture coordinates with other rounding, which moves a handful of samples across a texel
// edge (measured: 8-14 of 160,000 bytes); anything lost to a cut would be whole leaves' worth.
struct FrameDiff {
  size_t bytes = 0;
  double psnr = 0;
};
FrameDiff expect_same_frame(const image::Image& a, const image::Image& b, const char* what) {
  FrameDiff f;
  for (size_t i = 0; i < a.pixels.size() && i < b.pixels.size(); ++i)
    f.bytes += a.pixels[i] != b.pixels[i];
  EXPECT_LT(f.bytes, a.pixels.size() / 2000) << what << " changed the frame";
  f.psnr = image::compare(a, b).psnr_db;
  EXPECT_GT(f.psnr, 45.0) << what;
  return f;
}

TEST_F(RenderGL, BakedImpostorMatchesTrueGeometryFromTheBakingViewpoint) {
  BakeRig rig(*forest_);
  std::string err;
  ASSERT_TRUE(rig.init(err)) << err;
  auto& [gpu, renderer, atlas, b, hull] = rig;
  ASSERT_GT(hull.size(), 20u);
  for (uint32_t object : {0u, 3u}) {  // two instances: different yaw, scale and position
   for (bool fit_hull : {false, true}) {  // frustum fitted to the cylinder, or to the hull
    const gl::InstanceGPU inst = gpu.instance(object);
    const scene::Camera cam = rig.camera_on(inst, glm::vec3(14.0f, 3.0f, 18.0f));
    const int W = 256, H = 256;
    gl::Framebuffer fb(W, H);
    const glm::mat4 view = cam.view(), proj = cam.projection(1.0f, 0.1f, 500.0f);

    renderer.begin(fb, view, proj);
    const gl::TreeBatch batch{&gpu.mesh(0, 0), std::span<const gl::InstanceGPU>(&inst, 1)};
    renderer.draw_trees(std::span<const gl::TreeBatch>(&batch, 1));
    image::Image truth;
    gl::Readback::read_now(fb, truth);

    const gl::Slot slot = atlas.allocate(1);  // a whole 256 layer
    ASSERT_TRUE(slot.valid());
    const gl::BakedQuad q =
        atlas.bake(renderer, gpu.mesh(0, 0),
                   {cam.pos, inst, b.radius, b.height,
                    fit_hull ? std::span<const glm::vec3>(hull) : std::span<const glm::vec3>()},
                   slot);
    EXPECT_NEAR(glm::length(q.view_dir), 1.0f, 1e-4f);
    renderer.begin(fb, view, proj);
    gl::QuadDraw d = gl::place_quad(q, inst, b.height, slot);
    atlas.draw(std::span<gl::QuadDraw>(&d, 1), proj * view, cam.pos);
    image::Image imp;
    gl::Readback::read_now(fb, imp);
    atlas.free(slot);

    size_t union_px = 0;
    const double overlap = iou(coverage(imp), coverage(truth), union_px);
    const double psnr = image::compare(imp, truth).psnr_db;
    EXPECT_GT(union_px, size_t(W * H) / 20) << "the tree covers a good part of the frame";
    // Resampling the 256^2 texture softens one-pixel leaves and twigs and the screen-door
    // transparency adds dither where texels are minified, so the images cannot be equal:
    // measured here IoU 0.78-0.81 and 19.3-20.4 dB. Tried on purpose: the quad shifted by 2 px gives IoU 0.38-0.39 and 13.5-14.1 dB,
    // 10 % too large 0.38-0.40 and 13.1-13.7 dB.
    EXPECT_GT(overlap, 0.6) << "object " << object << " hull " << fit_hull;
    EXPECT_GT(psnr, 16.0) << "object " << object << " hull " << fit_hull;
    if (overlap <= 0.6 || psnr <= 16.0 || std::getenv("CANOPY_KEEP_IMAGES")) {
      std::string e;
      std::filesystem::create_directories("tests/artifacts/gl");
      image::write_image(imp, "tests/artifacts/gl/bake-impostor.png", e);
      image::write_image(truth, "tests/artifacts/gl/bake-truth.png", e);
    }
    std::printf("object %u, frustum fitted to the %s: coverage IoU %.3f over %zu px, PSNR %.1f dB\n",
                object, fit_hull ? "hull" : "cylinder", overlap, union_px, psnr);
   }
  }
}

// The octagon's cuts (pure CPU): whatever the points, the cuts lie in [0, 2] and neighbours
// sum to 2 or more (vertices on the square's edges), and every finite point is inside.
TEST(ImpostorOctagon, CutsHoldThePointsAndStayConvex) {
  const auto check = [](std::span<const glm::vec2> pts, float margin) {
    const glm::vec4 s = gl::octagon_cuts(pts, margin);
    for (int i = 0; i < 4; ++i) {
      EXPECT_GE(s[i], 0.0f);
      EXPECT_LE(s[i], 2.0f);
    }
    EXPECT_GE(s.y + s.w, 2.0f - 1e-5f);  // bottom edge
    EXPECT_GE(s.x + s.y, 2.0f - 1e-5f);  // right
    EXPECT_GE(s.x + s.z, 2.0f - 1e-5f);  // top
    EXPECT_GE(s.z + s.w, 2.0f - 1e-5f);  // left
    for (const glm::vec2& p : pts) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      EXPECT_LE(p.x + p.y, s.x + 1e-6f);
      EXPECT_LE(p.x - p.y, s.y + 1e-6f);
      EXPECT_LE(-p.x + p.y, s.z + 1e-6f);
      EXPECT_LE(-p.x - p.y, s.w + 1e-6f);
    }
    return s;
  };
  EXPECT_EQ(check({}, 0.05f), glm::vec4(2.0f)) << "no points: the whole square";
  const float nan = std::nanf("");
  const std::vector<glm::vec2> bad{{nan, 0.0f}, {0.0f, INFINITY}};
  EXPECT_EQ(check(bad, 0.05f), glm::vec4(2.0f));
  const std::vector<glm::vec2> corners{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  EXPECT_EQ(check(corners, 0.0f), glm::vec4(2.0f)) << "a full square is not cut";
  // A diamond touching the edges' midpoints: every corner cut to the diamond's edge.
  const std::vector<glm::vec2> diamond{{0, -1}, {1, 0}, {0, 1}, {-1, 0}};
  const glm::vec4 d = check(diamond, 0.0f);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(d[i], 1.0f, 1e-6f);
  check(std::vector<glm::vec2>{{0, 0}}, 0.1f);  // one point: cuts move out to stay on the edges
  check(std::vector<glm::vec2>{{0.9f, -0.95f}, {0.85f, -0.9f}}, 0.0f);  // a corner only
  check(diamond, std::nanf(""));  // a bad margin: no cut rather than a wrong one
  std::uint32_t state = 12345;
  const auto next = [&] {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / float(1u << 24) * 2.0f - 1.0f;
  };
  for (int round = 0; round < 50; ++round) {
    std::vector<glm::vec2> pts(size_t(1 + round % 7));
    for (glm::vec2& p : pts) p = {next(), next()};
    check(pts, 0.02f);
  }
}

// Impostors are drawn as octagons cut to the baked tree: every texel the bake covered lies
// inside (nothing is lost), a real share of the square's corners is left out (what the
// rasteriser no longer shades), and the frame drawn is the one the whole square gives.
TEST_F(RenderGL, ImpostorOctagonHoldsEveryCoveredTexel) {
  BakeRig rig(*forest_);
  std::string err;
  ASSERT_TRUE(rig.init(err)) << err;
  auto& atlas = rig.atlas;
  for (const glm::vec3& offset : kBesideViews) {
    const BakeRig::Baked baked = rig.bake_beside(offset);
    ASSERT_TRUE(baked.slot.valid());
    const gl::Slot slot = baked.slot;
    const glm::vec4 s = baked.q.cuts;
    for (int i = 0; i < 4; ++i) {
      EXPECT_GE(s[i], 0.0f);
      EXPECT_LE(s[i], 2.0f);
    }
    std::vector<uint8_t> rgba;
    atlas.read_slot(slot, rgba);
    const int n = atlas.size_of(slot.size_class);
    size_t covered = 0, outside = 0, in_octagon = 0;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const float a = 2.0f * (float(x) + 0.5f) / float(n) - 1.0f;
        const float c = 2.0f * (float(y) + 0.5f) / float(n) - 1.0f;
        const bool inside = a + c <= s.x && a - c <= s.y && -a + c <= s.z && -a - c <= s.w;
        in_octagon += inside;
        if (rgba[(size_t(y) * size_t(n) + size_t(x)) * 4 + 3] == 0) continue;
        ++covered;
        outside += !inside;
      }
    EXPECT_GT(covered, size_t(n * n) / 10);
    EXPECT_EQ(outside, 0u) << "covered texels outside the octagon, cuts " << s.x << " " << s.y
                           << " " << s.z << " " << s.w;
    const double share = double(in_octagon) / double(n * n);
    EXPECT_LT(share, 0.9) << "the octagon should leave the empty corners out";

    gl::QuadDraw d = gl::place_quad(baked.q, baked.inst, rig.b.height, slot);
    const image::Image cut = rig.draw_from_bake(baked, d);
    d.cuts = glm::vec4(2.0f);
    const image::Image whole = rig.draw_from_bake(baked, d);
    const FrameDiff f = expect_same_frame(cut, whole, "the octagon");
    std::printf(
        "octagon %.0f %% of the square (cuts %.2f %.2f %.2f %.2f), %zu texels covered; "
        "frame against the whole square: %zu bytes differ, %.1f dB\n",
        100.0 * share, double(s.x), double(s.y), double(s.z), double(s.w), covered, f.bytes,
        f.psnr);
    atlas.free(slot);
  }
}

// Texel row y of an n-texel square and band k of a shape overlap: the band's heights reach
// into [y, y + 1).
bool band_reaches_row(const gl::QuadShape& s, int k, int n, int y) {
  return s.edge(k) * n < (y + 1) * gl::kShapeSteps && s.edge(k + 1) * n > y * gl::kShapeSteps;
}
// Texel column x lies inside band k's span.
bool in_span(const gl::QuadShape& s, int k, int n, int x0, int x1) {
  return double(s.spans[size_t(2 * k)]) / 255.0 * n <= double(x0) + 1e-9 &&
         double(s.spans[size_t(2 * k + 1)]) / 255.0 * n >= double(x1) - 1e-9;
}

// A shape's bands (pure CPU): every texel with alpha, widened by the margin across and along,
// lies inside the span of every band its widened rows reach; bands with nothing near them are
// empty; bytes round outwards; the splits leave no more of the square inside than any others.
TEST(ImpostorShape, SpansHoldEveryCoveredTexelWidened) {
  constexpr int S = gl::kShapeSteps;
  const auto covered_inside = [&](const std::vector<uint8_t>& rgba, int n, int margin,
                                  const gl::QuadShape& s) {
    size_t bad = 0;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        if (rgba[(size_t(y) * size_t(n) + size_t(x)) * 4 + 3] == 0) continue;
        for (int yy = std::max(0, y - margin); yy < std::min(n, y + margin + 1); ++yy)
          for (int k = 0; k < gl::kShapeRows; ++k)
            bad += band_reaches_row(s, k, n, yy) &&
                   !in_span(s, k, n, std::max(0, x - margin), std::min(n, x + 1 + margin));
      }
    return bad;
  };
  // What bands at these splits would hold, in texels by steps, worked out plainly.
  const auto area_at = [&](const std::vector<uint8_t>& rgba, int n, int margin,
                           std::array<int, 3> splits) {
    gl::QuadShape at;
    for (size_t i = 0; i < 3; ++i) at.splits[i] = uint8_t(splits[i]);
    long area = 0;
    for (int k = 0; k < gl::kShapeRows; ++k) {
      int l = n, r = -1;
      for (int y = 0; y < n; ++y) {
        bool near = false;
        for (int yy = std::max(0, y - margin); yy < std::min(n, y + margin + 1); ++yy)
          near = near || band_reaches_row(at, k, n, yy);
        if (!near) continue;
        for (int x = 0; x < n; ++x)
          if (rgba[(size_t(y) * size_t(n) + size_t(x)) * 4 + 3])
            l = std::min(l, x), r = std::max(r, x);
      }
      if (r >= l)
        area += long(std::min(n, r + 1 + margin) - std::max(0, l - margin)) *
                (at.edge(k + 1) - at.edge(k));
    }
    return area;
  };
  const auto splits_of = [](const gl::QuadShape& s) {
    return std::array<int, 3>{s.edge(1), s.edge(2), s.edge(3)};
  };
  {  // nothing covered, or too few bytes: every band empty
    const std::vector<uint8_t> none(64 * 64 * 4, 0);
    const gl::QuadShape s = gl::shape_spans(none, 64, 3);
    for (int k = 0; k < gl::kShapeRows; ++k) EXPECT_TRUE(s.empty(k));
    EXPECT_EQ(gl::shape_share(s), 0.0f);
    const gl::QuadShape t = gl::shape_spans(std::span<const uint8_t>(none.data(), 100), 64, 3);
    for (int k = 0; k < gl::kShapeRows; ++k) EXPECT_TRUE(t.empty(k));
  }
  {  // a lollipop: a wide crown over a two-texel trunk; the trunk gets a band of its own
    const int n = 64;
    std::vector<uint8_t> rgba(size_t(n * n) * 4, 0);
    const auto set = [&](int x, int y) { rgba[(size_t(y) * n + size_t(x)) * 4 + 3] = 200; };
    for (int y = 2; y < 30; ++y) set(31, y), set(32, y);  // trunk
    for (int y = 30; y < 62; ++y)
      for (int x = 4; x < 60; ++x) set(x, y);  // crown
    const gl::QuadShape s = gl::shape_spans(rgba, n, 3);
    EXPECT_EQ(covered_inside(rgba, n, 3, s), 0u);
    // The trunk's bands end as high as they can with the crown 3 rows clear: rows 0-25, step
    // 13 (below that how they are split is a tie), each as wide as columns 31-32 widened by 3:
    // [28, 36) of 64, in steps of 1/255 rounded outwards.
    int trunk = 1;
    while (trunk < gl::kShapeRows && s.edge(trunk) != 13) ++trunk;
    ASSERT_LT(trunk, gl::kShapeRows) << "a split at step 13";
    for (int k = 0; k < trunk; ++k) {
      EXPECT_EQ(int(s.spans[size_t(2 * k)]), int(std::floor(28.0 / 64.0 * 255.0)));
      EXPECT_EQ(int(s.spans[size_t(2 * k + 1)]), int(std::ceil(36.0 / 64.0 * 255.0)));
    }
    // Everything above it as wide as the crown widened, [1, 63): 19 steps of 62 texels.
    const double want = (13.0 * 8.0 + 19.0 * 62.0) / (32.0 * 64.0);
    EXPECT_NEAR(double(gl::shape_share(s)), want, 0.01);
    EXPECT_LT(area_at(rgba, n, 3, splits_of(s)), area_at(rgba, n, 3, {8, 16, 24}));
  }
  {  // one covered texel: the one band that holds it is as tall as its rows widened, 5 of 32
    const int n = 32;
    std::vector<uint8_t> rgba(size_t(n * n) * 4, 0);
    rgba[(size_t(7) * n + 20) * 4 + 3] = 1;
    const gl::QuadShape s = gl::shape_spans(rgba, n, 2);
    EXPECT_EQ(covered_inside(rgba, n, 2, s), 0u);
    int full = 0;
    for (int k = 0; k < gl::kShapeRows; ++k) full += !s.empty(k);
    EXPECT_EQ(full, 1);
    EXPECT_EQ(area_at(rgba, n, 2, splits_of(s)), 5 * 5);  // columns 18-22, rows 5-9
  }
  std::uint32_t state = 777;
  const auto next = [&] {
    state = state * 1664525u + 1013904223u;
    return state >> 8;
  };
  for (int round = 0; round < 40; ++round) {  // random blobs and specks, several sizes
    const int n = 8 << (round % 5);
    std::vector<uint8_t> rgba(size_t(n * n) * 4, 0);
    const int specks = 1 + int(next() % 40);
    for (int i = 0; i < specks; ++i)
      rgba[(size_t(next() % uint32_t(n)) * n + next() % uint32_t(n)) * 4 + 3] =
          uint8_t(1 + next() % 255);
    const int margin = int(next() % 5);
    const gl::QuadShape s = gl::shape_spans(rgba, n, margin);
    EXPECT_EQ(covered_inside(rgba, n, margin, s), 0u) << "size " << n << " margin " << margin;
    ASSERT_TRUE(s.edge(1) > 0 && s.edge(1) < s.edge(2) && s.edge(2) < s.edge(3) && s.edge(3) < S);
    const long chosen = area_at(rgba, n, margin, splits_of(s));
    EXPECT_LE(chosen, area_at(rgba, n, margin, {8, 16, 24})) << "size " << n;
    for (int t = 0; t < 8; ++t) {  // no other splits hold less
      std::array<int, 3> other{};
      do {
        for (int& v : other) v = 1 + int(next() % uint32_t(S - 1));
        std::sort(other.begin(), other.end());
      } while (other[0] == other[1] || other[1] == other[2]);
      EXPECT_LE(chosen, area_at(rgba, n, margin, other)) << "size " << n;
    }
  }
}

// A quad's mip level, worked out on the CPU (pure CPU): hand-computed for a square quad facing a
// 90-degree camera, whose half-edge of 1 at distance d is 1/d of the half-viewport.
TEST(ImpostorSampling, LevelFromTheQuadsSizeOnScreen) {
  const glm::mat4 vp = glm::perspective(glm::radians(90.0f), 1.0f, 0.1f, 1e8f) *
                       glm::lookAt(glm::vec3(0.0f), glm::vec3(0, 0, -1), glm::vec3(0, 1, 0));
  const auto at = [](float z, float alpha) {
    gl::QuadDraw q;
    q.centre = {0.0f, 0.0f, z};
    q.right = {1.0f, 0.0f, 0.0f};
    q.up = {0.0f, 1.0f, 0.0f};
    q.alpha = alpha;
    return q;
  };
  const glm::vec2 viewport(800.0f, 800.0f);
  // 40 px from the centre to an edge, 64 texels: lod log2(64 / 40) = 0.678, level 1, dithered
  // by the lod.
  gl::QuadSampling s = gl::quad_sampling(at(-10.0f, 1.0f), 128, 5, vp, viewport);
  EXPECT_NEAR(s.px, 40.0f, 1e-3f);
  EXPECT_NEAR(s.lod, std::log2(64.0f / 40.0f), 1e-4f);
  EXPECT_EQ(s.level, 1);
  EXPECT_NEAR(s.dither, std::log2(64.0f / 40.0f), 1e-4f);
  // Magnified (160 px for 64 texels): level 0, cut at one half; a cross-fade dithers anyway.
  s = gl::quad_sampling(at(-2.5f, 1.0f), 128, 5, vp, viewport);
  EXPECT_NEAR(s.px, 160.0f, 1e-2f);
  EXPECT_EQ(s.level, 0);
  EXPECT_EQ(s.dither, 0.0f);
  EXPECT_EQ(gl::quad_sampling(at(-2.5f, 0.5f), 128, 5, vp, viewport).dither, 1.0f);
  EXPECT_EQ(gl::quad_sampling(at(-2.5f, -0.5f), 128, 5, vp, viewport).dither, 1.0f);
  // 5 px for 64 texels: lod 3.68, level 4, but the slot's chain ends at level 3.
  s = gl::quad_sampling(at(-80.0f, 1.0f), 128, 5, vp, viewport);
  EXPECT_NEAR(s.lod, std::log2(64.0f / 5.0f), 1e-3f);
  EXPECT_EQ(s.level, 4);
  EXPECT_EQ(gl::quad_sampling(at(-80.0f, 1.0f), 128, 3, vp, viewport).level, 3);
  // A wide viewport: both half-edges are 30 px (the aspect divides x, the height scales y).
  const glm::mat4 wide = glm::perspective(glm::radians(90.0f), 4.0f / 3.0f, 0.1f, 1e8f) *
                         glm::lookAt(glm::vec3(0.0f), glm::vec3(0, 0, -1), glm::vec3(0, 1, 0));
  EXPECT_NEAR(gl::quad_sampling(at(-10.0f, 1.0f), 128, 5, wide, {800.0f, 600.0f}).px, 30.0f, 1e-3f);
  // Extremes: 1e7 away (the coarsest level), behind the eye, a degenerate matrix: finite, level 0
  // where there is no size on screen.
  s = gl::quad_sampling(at(-1e7f, 1.0f), 128, 5, vp, viewport);
  EXPECT_GT(s.lod, 10.0f);
  EXPECT_EQ(s.level, 5);
  EXPECT_EQ(s.dither, 1.0f);
  s = gl::quad_sampling(at(-10.0f, 1.0f), 0, 5, vp, viewport);  // an empty slot: no texels
  EXPECT_TRUE(std::isfinite(s.lod));
  EXPECT_EQ(s.level, 0);
  for (const glm::mat4& m : {vp, glm::mat4(0.0f), glm::mat4(std::nanf(""))}) {
    s = gl::quad_sampling(at(m == vp ? 10.0f : -10.0f, 1.0f), 128, 5, m, viewport);
    EXPECT_EQ(s.px, 0.0f);
    EXPECT_EQ(s.lod, 0.0f);
    EXPECT_EQ(s.level, 0);
    EXPECT_EQ(s.dither, 0.0f);
  }
}

// Impostors drawn large are drawn as their shapes once refine() has read them (where a shape is
// no larger than the octagon): every texel the bake covered lies inside (nothing is lost), and
// the frame is the one the octagon gives.
TEST_F(RenderGL, ImpostorShapeHoldsEveryCoveredTexel) {
  BakeRig rig(*forest_);
  std::string err;
  ASSERT_TRUE(rig.init(err)) << err;
  auto& atlas = rig.atlas;
  int drawn = 0;
  for (const glm::vec3& offset : kBesideViews) {
    const BakeRig::Baked baked = rig.bake_beside(offset);
    ASSERT_TRUE(baked.slot.valid());
    const gl::Slot slot = baked.slot;
    const gl::BakedQuad& q = baked.q;
    gl::SlotShape shape;
    EXPECT_FALSE(atlas.shape_of(slot, shape)) << "not read until refine()";
    EXPECT_EQ(atlas.pending_shapes(), 1u);
    EXPECT_EQ(atlas.refine(), 1);
    EXPECT_EQ(atlas.pending_shapes(), 0u);
    ASSERT_TRUE(atlas.shape_of(slot, shape));
    const gl::QuadShape& s = shape.bands;

    std::vector<uint8_t> rgba;
    atlas.read_slot(slot, rgba);
    const int n = atlas.size_of(slot.size_class);
    size_t covered = 0, outside = 0, in_octagon = 0, in_shape = 0;
    const glm::vec4 c4 = q.cuts;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const float a = 2.0f * (float(x) + 0.5f) / float(n) - 1.0f;
        const float c = 2.0f * (float(y) + 0.5f) / float(n) - 1.0f;
        in_octagon += a + c <= c4.x && a - c <= c4.y && -a + c <= c4.z && -a - c <= c4.w;
        // The texel's centre inside the band whose heights hold it, between its span's ends.
        const double centre_step = (double(y) + 0.5) * gl::kShapeSteps / double(n);
        for (int k = 0; k < gl::kShapeRows; ++k)
          if (s.edge(k) <= centre_step && centre_step < s.edge(k + 1) && !s.empty(k)) {
            const double u = (double(x) + 0.5) / double(n) * 255.0;
            in_shape += s.spans[size_t(2 * k)] <= u && u <= s.spans[size_t(2 * k + 1)];
          }
        if (rgba[(size_t(y) * size_t(n) + size_t(x)) * 4 + 3] == 0) continue;
        ++covered;
        for (int k = 0; k < gl::kShapeRows; ++k)  // each band that reaches into the row
          outside += band_reaches_row(s, k, n, y) && !in_span(s, k, n, x, x + 1);
      }
    EXPECT_GT(covered, size_t(n * n) / 10);
    EXPECT_EQ(outside, 0u) << "covered texels outside the shape";
    // The shares by formula agree with the texels counted (within the texel grid's rounding).
    const double octagon_counted = double(in_octagon) / double(n * n);
    const double shape_counted = double(in_shape) / double(n * n);
    EXPECT_NEAR(double(shape.share), shape_counted, 0.02);
    EXPECT_NEAR(double(shape.octagon_share), octagon_counted, 0.02);
    EXPECT_NEAR(gl::octagon_share(q.cuts), shape.octagon_share, 1e-6);

    drawn += shape.drawn();
    const gl::QuadDraw d = gl::place_quad(q, baked.inst, rig.b.height, slot);
    const image::Image shaped = rig.draw_from_bake(baked, d);
    EXPECT_EQ(atlas.last_shaped(), shape.drawn() ? 1u : 0u);
    atlas.enable_shapes(false);
    const image::Image octagon = rig.draw_from_bake(baked, d);
    EXPECT_EQ(atlas.last_shaped(), 0u);
    atlas.enable_shapes(true);
    const FrameDiff f = expect_same_frame(shaped, octagon, "the shape");
    std::printf(
        "shape %.0f %% of the square against the octagon's %.0f %% (%s), %zu texels "
        "covered; frame against the octagon's: %zu bytes differ, %.1f dB\n",
        100.0 * double(shape.share), 100.0 * double(shape.octagon_share),
        shape.drawn() ? "drawn" : "octagon drawn", covered, f.bytes, f.psnr);
    atlas.free(slot);
    EXPECT_FALSE(atlas.shape_of(slot, shape)) << "a freed slot keeps no shape";
  }
  EXPECT_GE(drawn, 1) << "the views from beside the tree leave its trunk's sides out";
}

// Every mip level of a baked slot keeps the tree's coverage: the box filter of premultiplied
// colour keeps the mean alpha of level 0 down to the 4x4 level (8-bit rounding aside). Until
// 2026-12-20 levels 2 and below read past the texture's max level and were empty, so an
// impostor seen from twice its baking distance or more vanished; this test failed then.
TEST_F(RenderGL, EveryMipLevelKeepsTheCoverage) {
  BakeRig rig(*forest_);
  std::string err;
  ASSERT_TRUE(rig.init(err)) << err;
  auto& [gpu, renderer, atlas, b, hull] = rig;
  for (int size_class : {0, 1}) {  // 128 and 256
    const gl::InstanceGPU inst = gpu.instance(3);
    const scene::Camera cam = rig.camera_on(inst, glm::vec3(10.0f, 3.0f, 12.0f));
    const gl::Slot slot = atlas.allocate(size_class);
    ASSERT_TRUE(slot.valid());
    atlas.bake(renderer, gpu.mesh(0, 0), {cam.pos, inst, b.radius, b.height, hull}, slot);
    const int levels = atlas.levels_of(size_class);
    ASSERT_EQ(atlas.size_of(size_class) >> (levels - 1), 4) << "the chain ends at 4x4";
    double mean0 = 0;
    for (int level = 0; level < levels; ++level) {
      std::vector<uint8_t> rgba;
      atlas.read_slot(slot, rgba, level);
      const int n = atlas.size_of(size_class) >> level;
      ASSERT_EQ(rgba.size(), size_t(n) * size_t(n) * 4);
      double sum = 0;
      for (size_t i = 3; i < rgba.size(); i += 4) sum += rgba[i];
      const double mean = sum / (255.0 * double(n) * double(n));
      if (level == 0) {
        mean0 = mean;
        EXPECT_GT(mean0, 0.05) << "the tree covers part of the slot";
      }
      EXPECT_NEAR(mean, mean0, 0.01) << "size " << atlas.size_of(size_class) << " level " << level;
      std::printf("size %d level %d (%dx%d): mean alpha %.4f\n", atlas.size_of(size_class), level,
                  n, n, mean);
    }
    atlas.free(slot);
  }
}

// A cross-fade draws the incoming representation at alpha a and the outgoing one at -(1 - a)
// (kScreenDoorGlsl): the two keep disjoint pixels and together every pixel one of them would.
// With one noise for both, a fraction min(a, 1 - a) showed neither (a ghost of the tree, the
// sky through it) and as much showed both.
TEST_F(RenderGL, CrossFadeHalvesTakeComplementaryPixels) {
  BakeRig rig(*forest_);
  std::string err;
  ASSERT_TRUE(rig.init(err)) << err;
  auto& [gpu, renderer, atlas, b, hull] = rig;
  const gl::InstanceGPU inst = gpu.instance(2);
  const scene::Camera cam = rig.camera_on(inst, glm::vec3(12.0f, 2.0f, 15.0f));
  const int W = 200, H = 200;
  gl::Framebuffer fb(W, H);
  const glm::mat4 view = cam.view(), proj = cam.projection(1.0f, 0.1f, 500.0f);
  const auto trees = [&](std::initializer_list<float> alphas) {
    std::vector<gl::InstanceGPU> drawn;
    for (float a : alphas) {
      drawn.push_back(inst);
      drawn.back().alpha = a;
    }
    renderer.begin(fb, view, proj);
    const gl::TreeBatch batch{&gpu.mesh(0, 0), drawn};
    renderer.draw_trees(std::span<const gl::TreeBatch>(&batch, 1));
    image::Image out;
    gl::Readback::read_now(fb, out);
    return out;
  };
  const gl::Slot slot = atlas.allocate(1);
  ASSERT_TRUE(slot.valid());
  const gl::BakedQuad q =
      atlas.bake(renderer, gpu.mesh(0, 0), {cam.pos, inst, b.radius, b.height, hull}, slot);
  const auto quad = [&](float a) {
    gl::QuadDraw d = gl::place_quad(q, inst, b.height, slot);
    d.alpha = a;
    renderer.begin(fb, view, proj);
    atlas.draw(std::span<gl::QuadDraw>(&d, 1), proj * view, cam.pos);
    image::Image out;
    gl::Readback::read_now(fb, out);
    return coverage(out);
  };
  // The opaque tree and quad, once: what both ends of every fade are held to.
  const image::Image opaque = trees({1.0f});
  const auto covered = [](const std::vector<bool>& m) {
    return size_t(std::count(m.begin(), m.end(), true));
  };
  const size_t n_full = covered(coverage(opaque)), q_full = covered(quad(1.0f));
  EXPECT_GT(n_full, size_t(W * H) / 20) << "the tree covers a good part of the frame";
  for (float a : {0.25f, 0.5f, 0.8f}) {
    // The same tree at both ends of the fade: the frame is the opaque tree's, to the byte.
    EXPECT_EQ(trees({a, -(1.0f - a)}).pixels, opaque.pixels) << "alpha " << a;
    const MaskCounts t = count_masks(coverage(trees({a})), coverage(trees({-(1.0f - a)})));
    EXPECT_EQ(t.both, 0u) << "alpha " << a;
    EXPECT_NEAR(double(t.a) / double(n_full), double(a), 0.05) << "alpha " << a;
    EXPECT_NEAR(double(t.b) / double(n_full), 1.0 - double(a), 0.05) << "alpha " << a;

    // Impostor quads: a texel of coverage c is kept by the incoming side where the noise is
    // under c * a and by the outgoing one where it is over 1 - c * (1 - a): never both.
    const MaskCounts qc = count_masks(quad(a), quad(-(1.0f - a)));
    EXPECT_EQ(qc.both, 0u) << "alpha " << a;
    // Together as many pixels as the opaque quad (not the same ones: where texels are partly
    // covered, both are dithered, and the opaque quad cuts magnified edges at one half).
    const double ratio = double(qc.either) / double(std::max<size_t>(q_full, 1));
    EXPECT_NEAR(ratio, 1.0, 0.05) << "alpha " << a;
    std::printf(
        "alpha %.2f: tree %zu + %zu of %zu px, none twice; quad halves %zu px against "
        "%zu opaque (%.3f), %zu twice\n",
        double(a), t.a, t.b, n_full, qc.either, q_full, ratio, qc.both);
  }
  atlas.free(slot);
}

// One array shared by every class through a buddy allocator, under a byte cap: squares split
// and merge, positions are aligned to their size, and nothing is ever allocated over the cap.
TEST_F(RenderGL, AtlasSharesOneArrayUnderItsByteCap) {
  std::string err;
  const size_t layer = gl::ImpostorAtlas::slot_bytes(256), depth = 256 * 256 * 4;
  gl::ImpostorAtlas atlas;
  ASSERT_TRUE(atlas.init({{64, 128, 256}, 0, 64, 2 * layer + depth}, err)) << err;
  EXPECT_EQ(atlas.bytes(), 0u) << "the array is created on first use";
  // 2 layers of 256: room for 32 squares of 64, or 8 of 128, or 2 of 256, or mixes.
  std::vector<gl::Slot> small;
  std::set<std::tuple<int, int, int>> seen;
  for (int i = 0; i < 32; ++i) {
    const gl::Slot s = atlas.allocate(0);
    ASSERT_TRUE(s.valid()) << i;
    EXPECT_EQ(s.x % 64, 0);
    EXPECT_EQ(s.y % 64, 0);
    EXPECT_LT(s.x, 256);
    EXPECT_LT(s.y, 256);
    EXPECT_TRUE(seen.insert({s.layer, s.x, s.y}).second) << "no square handed out twice";
    small.push_back(s);
    ASSERT_LE(atlas.bytes(), atlas.max_bytes());
  }
  EXPECT_EQ(atlas.layers(), 2);
  EXPECT_FALSE(atlas.has_room(0));
  EXPECT_FALSE(atlas.allocate(0).valid()) << "full under the cap";
  EXPECT_FALSE(atlas.allocate(2).valid());
  // Free one aligned 128 worth of 64s: a 128 fits, a 256 does not.
  const gl::Slot first = small[0];
  int freed = 0;
  for (const gl::Slot& s : small) {
    if (s.layer == first.layer && (s.x & ~127) == (first.x & ~127) && (s.y & ~127) == (first.y & ~127)) {
      atlas.free(s);
      ++freed;
    }
  }
  ASSERT_EQ(freed, 4);
  EXPECT_TRUE(atlas.has_room(1));
  EXPECT_FALSE(atlas.has_room(2));
  const gl::Slot mid = atlas.allocate(1);
  ASSERT_TRUE(mid.valid());
  EXPECT_EQ(mid.x, first.x & ~127);
  EXPECT_EQ(mid.y, first.y & ~127);
  // Free everything: the squares merge back into whole layers.
  atlas.free(mid);
  for (const gl::Slot& s : small)
    if (!(s.layer == first.layer && (s.x & ~127) == (first.x & ~127) && (s.y & ~127) == (first.y & ~127)))
      atlas.free(s);
  const gl::Slot a = atlas.allocate(2), b = atlas.allocate(2);
  EXPECT_TRUE(a.valid() && b.valid()) << "both layers whole again";
  EXPECT_NE(a.layer, b.layer);
  EXPECT_EQ(atlas.used(2), 2);
  EXPECT_EQ(atlas.used(0), 0);
  EXPECT_LE(atlas.peak_bytes(), atlas.max_bytes());
  EXPECT_EQ(atlas.bytes(), 2 * layer + depth);
}

// A slot at an offset inside a shared layer, with baked neighbours on all four sides, draws
// exactly as in a layer where it is alone (texel rectangle and mip chain), and baking it leaves
// the neighbours' texels untouched (clear and viewport limited to the slot: without the scissor
// this test fails). The shader's clamp of samples to the slot is a second guard; with one empty
// texel of padding and nearest-mip sampling this view does not reach a neighbour without it.
TEST_F(RenderGL, AtlasSlotsAtOffsetsAreIndependent) {
  engine::GpuForest gpu(*forest_);
  gl::ForestRenderer renderer;
  std::string err;
  ASSERT_TRUE(renderer.init(err)) << err;
  const treegen::Bounds b = forest_->models()[0].tree.bounds;
  const gl::InstanceGPU inst = gpu.instance(1);
  const std::span<const glm::vec3> hull(forest_->models()[0].hull);
  const glm::vec3 centre(inst.x, inst.y + 0.5f * b.height * inst.scale, inst.z);
  scene::Camera cam;
  const glm::vec3 eye = centre + glm::vec3(30.0f, 4.0f, 40.0f);  // far: minified, lower mips
  cam.pos = eye;
  const glm::vec3 dir = glm::normalize(centre - eye);
  cam.yaw = scene::yaw_toward(dir);
  cam.pitch = scene::pitch_toward(dir);
  cam.fov = 40;
  gl::Framebuffer fb(96, 96);
  const glm::mat4 view = cam.view(), proj = cam.projection(1.0f, 0.1f, 500.0f);
  auto render = [&](bool crowded) {
    gl::ImpostorAtlas atlas;
    EXPECT_TRUE(atlas.init({{64, 128, 256}, 1, 1, 0}, err)) << err;
    std::vector<gl::Slot> slots;
    for (int i = 0; i < 16; ++i) slots.push_back(atlas.allocate(0));
    // The square at (64, 64) has neighbours in the layer on all four sides.
    const auto it = std::find_if(slots.begin(), slots.end(),
                                 [](const gl::Slot& s) { return s.x == 64 && s.y == 64; });
    EXPECT_NE(it, slots.end());
    const gl::Slot target = *it;
    if (crowded) {  // fill the neighbours with other trees, fitted to the hull (edge to edge)
      for (size_t i = 0; i < slots.size(); ++i) {
        if (slots[i].x == 64 && slots[i].y == 64) continue;
        const gl::InstanceGPU other = gpu.instance(uint32_t(i % 5));
        const glm::vec3 oc(other.x, other.y + 0.5f * b.height * other.scale, other.z);
        atlas.bake(renderer, gpu.mesh(0, 0), {oc + glm::vec3(6.0f, 2.0f, 8.0f), other, b.radius, b.height, hull},
                   slots[i]);
      }
    }
    std::vector<std::vector<uint8_t>> before(slots.size()), after(slots.size());
    for (size_t i = 0; i < slots.size(); ++i) atlas.read_slot(slots[i], before[i]);
    const gl::BakedQuad q = atlas.bake(renderer, gpu.mesh(0, 0), {eye, inst, b.radius, b.height, hull}, target);
    for (size_t i = 0; i < slots.size(); ++i) {
      atlas.read_slot(slots[i], after[i]);
      if (slots[i].x == 64 && slots[i].y == 64) EXPECT_NE(before[i], after[i]) << "the target was baked";
      else EXPECT_EQ(before[i], after[i]) << "neighbour at " << slots[i].x << "," << slots[i].y;
    }
    renderer.begin(fb, view, proj);
    gl::QuadDraw d = gl::place_quad(q, inst, b.height, target);
    atlas.draw(std::span<gl::QuadDraw>(&d, 1), proj * view, eye);
    image::Image img;
    gl::Readback::read_now(fb, img);
    return img;
  };
  const image::Image alone = render(false), crowded = render(true);
  size_t covered = 0;
  for (bool c : coverage(alone)) covered += c;
  EXPECT_GT(covered, 100u) << "the impostor is on screen";
  EXPECT_EQ(alone.pixels, crowded.pixels);
}

// The engine's atlas is capped by impostors.cache_mb: flying through a forest with a budget far
// below what the views would like, texture memory never exceeds it. It is allocated at the
// budget when the engine starts (within one layer), so it never grows (copies) mid-flight.
TEST_F(RenderGL, EngineTextureMemoryStaysWithinCacheBudget) {
  engine::Engine eng(*forest_);
  std::string err;
  impostor::Config cfg;
  cfg.cache_mb = 1.5f;
  cfg.all_true_fraction = -1.0f;  // the test forest fits a 20 FPS budget true: bake regardless
  ASSERT_TRUE(eng.init(cfg, err)) << err;
  const size_t budget = size_t(eng.cache().budget_bytes());
  ASSERT_GT(budget, 0u);
  const int top = eng.config().max_texels;
  const size_t layer =
      gl::ImpostorAtlas::layers_bytes(top, 2) - gl::ImpostorAtlas::layers_bytes(top, 1);
  EXPECT_LE(eng.atlas_bytes(), budget);
  EXPECT_GT(eng.atlas_bytes() + layer, budget) << "allocated up front";
  engine::View view = eng.make_view();
  gl::Framebuffer fb(320, 240);
  size_t peak = 0;
  uint32_t bakes = 0;
  scene::Camera cam = overview(*forest_);
  for (int frame = 0; frame < 40; ++frame) {
    cam.pos.z = 30.0f - 1.2f * float(frame);  // through the forest, trees near and far
    cam.yaw = 8.0f * float(frame);
    const engine::FrameStats s =
        eng.render(view, {cam, engine::Mode::Impostor, 20.0f, 50.0 * frame, 50.0f, {}}, fb);
    bakes += s.bakes;
    peak = std::max(peak, eng.atlas_bytes());
    ASSERT_LE(eng.atlas_bytes(), budget) << "frame " << frame;
    ASSERT_LE(eng.cache().stats().bytes, budget) << "frame " << frame;
  }
  EXPECT_GT(bakes, 10u);
  EXPECT_EQ(eng.atlas().grows(), 0u) << "never reallocated while rendering";
  EXPECT_LT(eng.config().max_texels, 512) << "largest size class lowered to fit the budget";
  std::printf("budget %zu KiB, atlas peak %zu KiB, %u bakes, largest impostor %d px\n", budget >> 10,
              peak >> 10, bakes, eng.config().max_texels);
}

// Ground shadows: the coverage texture has each tree where it stands (world x, z -> u, v), and
// the drawn ground under the trees is darker with shadows than without, elsewhere unchanged.
TEST_F(RenderGL, GroundShadowsFallUnderTheTrees) {
  engine::GpuForest gpu(*forest_);
  ASSERT_NE(gpu.terrain(), nullptr);
  gl::ForestRenderer renderer;
  std::string err;
  ASSERT_TRUE(renderer.init(err)) << err;
  gl::GpuTerrain& terrain = *gpu.terrain();
  const glm::vec2 size = forest_->layout().spec.terrain->size;
  const int texels = 256;
  for (uint32_t object : {0u, 2u}) {  // one tree at a time: its coverage centroid
    const gl::InstanceGPU inst = gpu.instance(object);
    const gl::TreeBatch batch{&gpu.mesh(0, 0), std::span<const gl::InstanceGPU>(&inst, 1)};
    ASSERT_TRUE(renderer.render_ground_shadow(terrain, size, std::span<const gl::TreeBatch>(&batch, 1),
                                              texels, err)) << err;
    std::vector<uint8_t> px(size_t(texels) * texels * 4);
    glGetTextureImage(terrain.shadow(), 0, GL_RGBA, GL_UNSIGNED_BYTE, GLsizei(px.size()), px.data());
    double sum = 0, su = 0, sv = 0;
    for (int v = 0; v < texels; ++v)
      for (int u = 0; u < texels; ++u) {
        const double a = px[(size_t(v) * texels + size_t(u)) * 4 + 3] / 255.0;
        sum += a, su += a * (u + 0.5), sv += a * (v + 0.5);
      }
    ASSERT_GT(sum, 50.0) << "the tree covers some ground";
    const double x = (su / sum / texels - 0.5) * double(size.x), z = (sv / sum / texels - 0.5) * double(size.y);
    const float r = forest_->models()[0].tree.bounds.radius * inst.scale;
    EXPECT_NEAR(x, double(inst.x), 0.5 * double(r)) << "object " << object;
    EXPECT_NEAR(z, double(inst.z), 0.5 * double(r)) << "object " << object;
  }

  // The whole forest, seen from beside a tree looking down at its foot: darker with shadows.
  std::vector<gl::InstanceGPU> all;
  for (uint32_t i = 0; i < forest_->instances().size(); ++i) all.push_back(gpu.instance(i));
  const gl::TreeBatch forest_batch{&gpu.mesh(0, 0), all};
  const gl::InstanceGPU t = gpu.instance(0);
  scene::Camera cam;
  cam.pos = glm::vec3(t.x + 5.0f, t.y + 2.0f, t.z + 5.0f);
  const glm::vec3 dir = glm::normalize(glm::vec3(t.x, t.y, t.z) - cam.pos);
  cam.yaw = scene::yaw_toward(dir);
  cam.pitch = scene::pitch_toward(dir);
  cam.fov = 60;
  gl::Framebuffer fb(128, 96);
  auto draw_ground = [&](const gl::GpuTerrain& ground) {
    renderer.begin(fb, cam.view(), cam.projection(128.0f / 96.0f, 0.1f, 500.0f));
    renderer.draw_terrain(ground, every_tile(ground));
    image::Image img;
    gl::Readback::read_now(fb, img);
    return img;
  };
  const engine::GpuForest plain(*forest_);  // its terrain has no shadow texture
  ASSERT_EQ(plain.terrain()->shadow(), 0u);
  ASSERT_TRUE(renderer.render_ground_shadow(terrain, size, std::span<const gl::TreeBatch>(&forest_batch, 1),
                                            texels, err)) << err;
  const image::Image lit = draw_ground(*plain.terrain()), shaded = draw_ground(terrain);
  const std::vector<bool> ground = coverage(lit);  // not sky
  double sum_lit = 0, sum_shaded = 0;
  size_t n = 0, darker = 0;
  for (size_t i = 0; i < ground.size(); ++i) {
    if (!ground[i]) continue;
    const double a = lit.pixels[i * 4] + lit.pixels[i * 4 + 1] + lit.pixels[i * 4 + 2];
    const double b = shaded.pixels[i * 4] + shaded.pixels[i * 4 + 1] + shaded.pixels[i * 4 + 2];
    sum_lit += a, sum_shaded += b, ++n;
    darker += b < 0.75 * a;
    EXPECT_LE(b, a + 3.0) << "shadows never brighten the ground";
  }
  ASSERT_GT(n, ground.size() / 3) << "the view is mostly ground";
  std::printf("ground under the tree: mean %.1f without shadows, %.1f with; %zu of %zu px darker by 25 %%+\n",
              sum_lit / double(n), sum_shaded / double(n), darker, n);
  EXPECT_LT(sum_shaded, 0.95 * sum_lit);
  EXPECT_GT(darker, n / 20);
}

// Cluster impostors (cluster_factor): seen from far away, the k-means clusters of the tiny
// forest become one object each, baked into one impostor that looks like their trees; close
// by, the trees are single objects again.
// The terrain is drawn by tiles; the engine picks those not outside the frustum (scene's
// planes) and the renderer draws what it is given: the image is the same as drawing every tile,
// with fewer triangles, and every triangle is in exactly one tile.
TEST_F(RenderGL, TerrainTilesOutsideTheViewAreSkipped) {
  engine::GpuForest gpu(*forest_);
  const gl::GpuTerrain* ground = gpu.terrain();
  ASSERT_NE(ground, nullptr);
  const gl::GpuTerrain& terrain = *ground;
  const std::vector<gl::GpuTerrain::Tile> tiles = terrain.tiles();
  GLsizei indices = 0;
  for (size_t i = 0; i < tiles.size(); ++i) {
    EXPECT_EQ(tiles[i].first, indices) << "tiles are contiguous, in order";
    indices += tiles[i].count;
  }
  EXPECT_EQ(indices, terrain.count());
  EXPECT_EQ(tiles.size(), size_t(gl::GpuTerrain::kTiles * gl::GpuTerrain::kTiles));
  gl::ForestRenderer renderer;
  std::string err;
  ASSERT_TRUE(renderer.init(err)) << err;
  gl::Framebuffer fb(128, 96);
  const float aspect = 128.0f / 96.0f;
  std::vector<uint32_t> picked;
  const auto draw = [&](const scene::Camera& cam, bool cull, size_t& triangles) {
    renderer.begin(fb, cam.view(), cam.projection(aspect, engine::kNearPlane, engine::kFarPlane));
    if (cull) {
      gpu.visible_tiles(
          scene::Frustum::from_camera(cam, aspect, engine::kNearPlane, engine::kFarPlane), picked);
      renderer.draw_terrain(terrain, picked);
    } else {
      renderer.draw_terrain(terrain, every_tile(terrain));
    }
    triangles = renderer.terrain_triangles_drawn();
    image::Image img;
    gl::Readback::read_now(fb, img);
    return img;
  };
  const size_t all = size_t(terrain.count()) / 3;
  scene::Camera corner;  // near one corner, looking out of the terrain (+Z)
  corner.pos = {-18.0f, forest_->layout().ground(-18, 18) + 2.0f, 18.0f};
  corner.yaw = 180;
  corner.pitch = -10;
  corner.fov = 60;
  scene::Camera above;  // high above the centre, looking straight down: everything in view
  above.pos = {0.0f, 200.0f, 0.0f};
  above.pitch = -89.9f;
  above.fov = 60;
  size_t culled = 0, full = 0;
  for (const scene::Camera& cam : {corner, above}) {
    const image::Image a = draw(cam, true, culled), b = draw(cam, false, full);
    EXPECT_EQ(full, all);
    EXPECT_EQ(a.pixels, b.pixels) << "culling changes no pixel";
  }
  EXPECT_EQ(culled, all) << "seen from above, every tile is drawn";
  draw(corner, true, culled);
  std::printf("terrain: %zu of %zu triangles drawn from a corner\n", culled, all);
  EXPECT_LT(culled, all / 4) << "from the corner most tiles are outside the view";
  EXPECT_GT(culled, 0u);
  // The renderer draws exactly what it is given: no tile, nothing; indices out of range are
  // ignored.
  renderer.begin(fb, corner.view(), corner.projection(aspect, 0.1f, 500.0f));
  renderer.draw_terrain(terrain, std::vector<uint32_t>{});
  EXPECT_EQ(renderer.terrain_triangles_drawn(), 0u);
  renderer.draw_terrain(terrain, std::vector<uint32_t>{0u, uint32_t(tiles.size()), 99999u});
  EXPECT_EQ(renderer.terrain_triangles_drawn(), size_t(tiles[0].count) / 3);
}

// On llvmpipe (no timer queries) a view times its first kTimedWarmup frames and then one in
// kTimedEvery, so that timing does not serialise every frame.
TEST_F(RenderGL, SoftwareTimingSamplesFrames) {
  engine::Engine eng(*forest_);
  std::string err;
  ASSERT_TRUE(eng.init({}, err)) << err;
  engine::View view = eng.make_view();
  gl::Framebuffer fb(64, 48);
  const bool software =
      std::string(reinterpret_cast<const char*>(glGetString(GL_RENDERER))).find("llvmpipe") !=
      std::string::npos;
  const uint64_t frames = engine::kTimedWarmup + 3 * engine::kTimedEvery;
  uint64_t timed = 0;
  for (uint64_t f = 0; f < frames; ++f)
    timed +=
        eng.render(view,
                   {overview(*forest_), engine::Mode::Impostor, 20.0f, double(f) * 50.0, 0.0f, {}},
                   fb)
            .timed;
  EXPECT_EQ(timed, software ? engine::kTimedWarmup + 3 : frames);

  gl::GpuTimer timer(false);
  int results = 0;
  timer.set_sampling(false);
  timer.begin({});
  timer.end();
  timer.collect([&](const gl::TimerTag&, double) { ++results; });
  EXPECT_EQ(results, 0) << "an unsampled measurement records nothing";
  timer.set_sampling(true);
  timer.begin({});
  timer.end();
  timer.collect([&](const gl::TimerTag&, double ms) {
    ++results;
    EXPECT_GE(ms, 0.0);
  });
  EXPECT_EQ(results, 1);
}

TEST_F(RenderGL, FarClustersBecomeOneImpostorEach) {
  engine::Engine eng(*forest_);
  std::string err;
  impostor::Config cfg;
  cfg.cluster_factor = 3.0f;
  cfg.all_true_fraction = -1.0f;  // the five objects would fit the budget true
  ASSERT_TRUE(eng.init(cfg, err)) << err;
  const size_t clusters = forest_->layout().clusters.clusters.size();
  ASSERT_GE(clusters, 2u);
  engine::View view = eng.make_view();
  gl::Framebuffer fb(160, 120);
  scene::Camera far;
  far.pos = {0.0f, forest_->layout().ground(0, 150) + 25.0f, 150.0f};
  const glm::vec3 dir = glm::normalize(glm::vec3(0, forest_->layout().ground(0, 0) + 4.0f, 0) - far.pos);
  far.yaw = scene::yaw_toward(dir);
  far.pitch = scene::pitch_toward(dir);
  far.fov = 30;  // the clusters cover a small part of the frame: not critical
  engine::FrameStats s;
  for (int frame = 0; frame < 12; ++frame)
    s = eng.render(view, {far, engine::Mode::Impostor, 20.0f, 50.0 * frame, 50.0f, {}}, fb);
  EXPECT_EQ(s.visible, 5u);
  EXPECT_EQ(s.clusters, clusters) << "every cluster is far";
  EXPECT_EQ(s.impostors, clusters) << "one impostor per cluster, once baked";
  EXPECT_EQ(s.true_draws, 0u);
  image::Image imp, truth;
  gl::Readback::read_now(fb, imp);
  eng.render(view, {far, engine::Mode::True, 20.0f, 50.0 * 12, 50.0f, {}}, fb);
  gl::Readback::read_now(fb, truth);
  size_t union_px = 0;
  const double overlap = iou(coverage(imp), coverage(truth), union_px);
  const double psnr = image::compare(imp, truth).psnr_db;
  std::printf("cluster impostors against true geometry: IoU %.3f over %zu px, PSNR %.1f dB\n", overlap,
              union_px, psnr);
  EXPECT_GT(union_px, 300u);
  EXPECT_GT(overlap, 0.5);
  EXPECT_GT(psnr, 16.0);

  scene::Camera near = overview(*forest_);
  near.pos = {0.0f, forest_->layout().ground(0, 8) + 3.0f, 8.0f};
  s = eng.render(view, {near, engine::Mode::Impostor, 20.0f, 50.0 * 13, 50.0f, {}}, fb);
  EXPECT_EQ(s.clusters, 0u) << "inside the forest every tree is its own object";
  EXPECT_GT(s.visible, 0u);
}

}  // namespace
}  // namespace canopy
