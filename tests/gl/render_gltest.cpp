// GL-tier tests of the renderer: a reference image of a tiny forest, PBO readback, and impostor
// baking checked against true geometry from the baking viewpoint.
#include <gtest/gtest.h>

#include <cmath>

#include "engine/engine.hpp"
#include "engine/forest.hpp"
#include "engine/gpu_forest.hpp"
#include "gl/context.hpp"
#include "gl/impostor_atlas.hpp"
#include "gl/readback.hpp"
#include "gl/renderer.hpp"
#include "gl_test_util.hpp"

namespace canopy {
namespace {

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
      eng.render(view, {overview(*forest_), engine::Mode::True, 20.0f, 0.0, 0.0f}, fb);
  EXPECT_EQ(s.visible, 5u) << "all five trees are in front of the camera";
  image::Image img;
  gl::Readback::read_now(fb, img);
  // llvmpipe versions differ in rounding and edge rules by a level or two on a few pixels;
  // a wrong transform, colour or missing tree moves the mean by tens of levels.
  EXPECT_TRUE(testing::matches_reference(img, "tiny-forest", {2.0, 30.0}));
}

TEST_F(RenderGL, PboReadbackEqualsSynchronousRead) {
  engine::Engine eng(*forest_);
  std::string err;
  ASSERT_TRUE(eng.init({}, err)) << err;
  engine::View view = eng.make_view();
  gl::Framebuffer fb(96, 64);
  gl::Readback rb;
  image::Image first, async_img, sync_img;
  eng.render(view, {overview(*forest_), engine::Mode::True, 20.0f, 0.0, 0.0f}, fb);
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

// Intersection over union of two coverage masks.
double iou(const std::vector<bool>& a, const std::vector<bool>& b, size_t& union_px) {
  size_t inter = 0;
  union_px = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    inter += a[i] && b[i];
    union_px += a[i] || b[i];
  }
  return union_px ? double(inter) / double(union_px) : 0.0;
}

TEST_F(RenderGL, BakedImpostorMatchesTrueGeometryFromTheBakingViewpoint) {
  engine::GpuForest gpu(*forest_);
  gl::ForestRenderer renderer;
  std::string err;
  ASSERT_TRUE(renderer.init(err)) << err;
  gl::ImpostorAtlas atlas;
  ASSERT_TRUE(atlas.init({{256, 2, 2}}, err)) << err;
  const treegen::Bounds b = forest_->models()[0].tree.bounds;

  const std::vector<glm::vec3>& hull = forest_->models()[0].hull;
  ASSERT_GT(hull.size(), 20u);
  for (uint32_t object : {0u, 3u}) {  // two instances: different yaw, scale and position
   for (bool fit_hull : {false, true}) {  // frustum fitted to the cylinder, or to the hull
    const gl::InstanceGPU inst = gpu.instance(object);
    scene::Camera cam;
    const glm::vec3 centre(inst.x, inst.y + 0.5f * b.height * inst.scale, inst.z);
    cam.pos = centre + glm::vec3(14.0f, 3.0f, 18.0f);
    const glm::vec3 dir = glm::normalize(centre - cam.pos);
    cam.yaw = scene::yaw_toward(dir);
    cam.pitch = scene::pitch_toward(dir);
    cam.fov = 50;
    const int W = 256, H = 256;
    gl::Framebuffer fb(W, H);
    const glm::mat4 view = cam.view(), proj = cam.projection(1.0f, 0.1f, 500.0f);

    renderer.begin(fb, view, proj);
    const gl::TreeBatch batch{&gpu.mesh(0, 0), std::span<const gl::InstanceGPU>(&inst, 1)};
    renderer.draw_trees(std::span<const gl::TreeBatch>(&batch, 1));
    image::Image truth;
    gl::Readback::read_now(fb, truth);

    const gl::Slot slot = atlas.allocate(0);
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

}  // namespace
}  // namespace canopy
