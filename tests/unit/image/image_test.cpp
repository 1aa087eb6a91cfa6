// canopy::image comparisons on hand-made images (no files, no GL).
#include "image/image.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using canopy::image::Image;

Image filled(int w, int h, uint8_t v) {
  Image img(w, h);
  for (auto& p : img.pixels) p = v;
  return img;
}

void set(Image& img, int x, int y, uint8_t r, uint8_t g, uint8_t b, uint8_t a = 255) {
  uint8_t* p = img.row(y) + x * 4;
  p[0] = r, p[1] = g, p[2] = b, p[3] = a;
}

TEST(Image, PsnrOfOneWrongPixel) {
  Image a = filled(10, 10, 0), b = a;
  set(b, 3, 4, 255, 255, 255);  // 3 of 300 channels off by 255: mse = 255^2 / 100
  const auto c = canopy::image::compare(a, b);
  ASSERT_TRUE(c.same_size);
  EXPECT_NEAR(c.psnr_db, 20.0, 1e-9);
  EXPECT_EQ(c.max_abs, 255);
  EXPECT_NEAR(c.mean_abs, 2.55, 1e-9);
  EXPECT_EQ(canopy::image::compare(a, a).psnr_db, 99.0);
  EXPECT_FALSE(canopy::image::compare(a, filled(10, 9, 0)).same_size);
}

TEST(Image, BoxDownsampleAveragesBlocksAndEdges) {
  Image img = filled(5, 3, 0);
  // Block (0,0) is 4x3 = 12 pixels: red (255 + 9) / 12 = 22, green (8 + 4) / 12 = 1,
  // blue (6 + 0) / 12 = 0.5, rounded up to 1. Block (1,0) is the 1x3 column x = 4: red 3 / 3.
  set(img, 0, 0, 255, 8, 6, 0);
  set(img, 1, 1, 9, 4, 0, 0);
  set(img, 4, 2, 3, 0, 0, 0);
  const Image d = canopy::image::box_downsample(img, 4);
  ASSERT_EQ(d.width, 2);
  ASSERT_EQ(d.height, 1);
  const uint8_t* p = d.row(0);
  EXPECT_EQ(p[0], 22);
  EXPECT_EQ(p[1], 1);
  EXPECT_EQ(p[2], 1);
  EXPECT_EQ(p[3], 0);
  EXPECT_EQ(p[4], 3 / 3);
  EXPECT_EQ(p[7], 0);
  const Image same = canopy::image::box_downsample(img, 1);
  EXPECT_EQ(same.pixels, img.pixels);
  EXPECT_EQ(canopy::image::box_downsample(Image{}, 4).width, 0);
}

// The reason for the box filter: a checkerboard against its own inverse (what one-pixel
// foliage does between true geometry and an impostor) is as different as images get per pixel,
// and identical once 2x2 blocks are averaged; a shifted shape stays different.
TEST(Image, BoxFilteredComparisonIgnoresAliasingNotShape) {
  Image a = filled(16, 16, 0), b = a;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      const uint8_t v = (x + y) % 2 ? 200 : 0;
      set(a, x, y, v, v, v);
      set(b, x, y, uint8_t(200 - v), uint8_t(200 - v), uint8_t(200 - v));
    }
  EXPECT_LT(canopy::image::compare(a, b).psnr_db, 8.5);
  EXPECT_EQ(canopy::image::compare(canopy::image::box_downsample(a, 2),
                                   canopy::image::box_downsample(b, 2))
                .psnr_db,
            99.0);
  Image left = filled(16, 16, 0), right = left;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 8; ++x) {
      set(left, x, y, 200, 200, 200);
      set(right, x + 8, y, 200, 200, 200);
    }
  EXPECT_LT(canopy::image::compare(canopy::image::box_downsample(left, 2),
                                   canopy::image::box_downsample(right, 2))
                .psnr_db,
            8.5);
}

}  // namespace
