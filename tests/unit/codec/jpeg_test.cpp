#include "codec/jpeg.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

namespace canopy::codec {
namespace {

std::vector<uint8_t> gradient(int w, int h) {
  std::vector<uint8_t> px(size_t(w) * h * 4);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = &px[(size_t(y) * w + x) * 4];
      p[0] = uint8_t(x * 255 / (w - 1));
      p[1] = uint8_t(y * 255 / (h - 1));
      p[2] = 96;
      p[3] = 255;
    }
  return px;
}

double mean_abs_error(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); i += 4)
    for (int c = 0; c < 3; ++c) s += std::abs(int(a[i + c]) - int(b[i + c]));
  return s / double(a.size() / 4 * 3);
}

TEST(Jpeg, RoundTripKeepsSizeAndContent) {
  const int w = 320, h = 240;
  auto px = gradient(w, h);
  JpegEncoder enc;
  std::vector<uint8_t> jpg;
  ASSERT_TRUE(enc.encode(px.data(), w, h, 90, false, jpg)) << enc.error();
  EXPECT_GT(jpg.size(), 100u);
  EXPECT_LT(jpg.size(), px.size() / 4);  // a smooth gradient compresses well
  JpegDecoder dec;
  int dw = 0, dh = 0;
  std::vector<uint8_t> out;
  ASSERT_TRUE(dec.decode(jpg, dw, dh, out)) << dec.error();
  EXPECT_EQ(dw, w);
  EXPECT_EQ(dh, h);
  EXPECT_LT(mean_abs_error(px, out), 3.0);  // quality 90 on a gradient: within a few levels
}

TEST(Jpeg, BottomUpFlipsRows) {
  const int w = 64, h = 64;
  auto px = gradient(w, h);
  JpegEncoder enc;
  std::vector<uint8_t> jpg;
  ASSERT_TRUE(enc.encode(px.data(), w, h, 95, true, jpg));
  JpegDecoder dec;
  int dw = 0, dh = 0;
  std::vector<uint8_t> out;
  ASSERT_TRUE(dec.decode(jpg, dw, dh, out));
  // Top row of the output is the source's bottom row: green ~255 there.
  EXPECT_GT(out[1], 240);
  EXPECT_LT(out[(size_t(h - 1) * w) * 4 + 1], 15);
}

TEST(Jpeg, LowerQualityIsSmaller) {
  const int w = 256, h = 256;
  std::vector<uint8_t> px(size_t(w) * h * 4);
  uint32_t s = 12345;
  for (auto& v : px) v = uint8_t((s = s * 1664525u + 1013904223u) >> 24);
  JpegEncoder enc;
  std::vector<uint8_t> hi, lo;
  ASSERT_TRUE(enc.encode(px.data(), w, h, 95, false, hi));
  ASSERT_TRUE(enc.encode(px.data(), w, h, 30, false, lo));
  EXPECT_LT(lo.size(), hi.size());
}

TEST(Jpeg, BadInputIsAnErrorNotACrash) {
  JpegEncoder enc;
  std::vector<uint8_t> jpg;
  EXPECT_FALSE(enc.encode(nullptr, 10, 10, 80, false, jpg));
  EXPECT_FALSE(enc.error().empty());
  JpegDecoder dec;
  int w = 0, h = 0;
  std::vector<uint8_t> out;
  const std::vector<uint8_t> garbage = {0xff, 0xd8, 0x00, 0x01, 0x02};
  EXPECT_FALSE(dec.decode(garbage, w, h, out));
  EXPECT_FALSE(dec.decode({}, w, h, out));
}

}  // namespace
}  // namespace canopy::codec
