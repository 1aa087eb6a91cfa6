// canopy::image — RGBA8 images in memory, files through OpenImageIO, and comparisons.
//
// PURPOSE
//   The one place that reads/writes image files (PNG, EXR, anything OpenImageIO knows) and
//   compares frames (PSNR, max/mean absolute difference, diff images) for reference tests and
//   the benchmark's true-geometry reference frames.
// USAGE
//   Image img{w, h}; ...fill img.pixels (top row first, RGBA8)...
//   std::string err; if (!write_image(img, "out.png", err)) ...;
//   Comparison c = compare(a, b);   // c.psnr_db, c.max_abs, c.mean_abs
//   compare(box_downsample(a, 4), box_downsample(b, 4))  // the same without pixel aliasing
// DOES NOT
//   Encode the streaming JPEG (see stream/encoder), touch GL, or flip rows: producers hand over
//   top-row-first pixels.
// THREADING
//   Free functions, no shared state: any thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace canopy::image {

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;  // RGBA8, rows top to bottom, tightly packed
  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(static_cast<size_t>(w) * h * 4, 0) {}
  uint8_t* row(int y) { return pixels.data() + static_cast<size_t>(y) * width * 4; }
  const uint8_t* row(int y) const { return pixels.data() + static_cast<size_t>(y) * width * 4; }
};

// Writes atomically (temp file + rename). .exr is written as half float.
bool write_image(const Image& img, const std::string& path, std::string& error);
// Reads any format into RGBA8 (alpha = 255 when the file has none).
bool read_image(const std::string& path, Image& out, std::string& error);

struct Comparison {
  bool same_size = false;
  double psnr_db = 0;   // over RGB; +inf is reported as 99 (identical)
  double max_abs = 0;   // largest per-channel difference, 0..255
  double mean_abs = 0;  // mean per-channel difference, 0..255
};
// Compares RGB channels (alpha ignored).
Comparison compare(const Image& a, const Image& b);
// Each `factor` x `factor` block averaged into one pixel (all four channels, rounded); a
// partial block at the right or bottom edge averages what it has. factor <= 1: a copy.
// Comparing box-filtered frames takes out pixel-level aliasing (one-pixel foliage that true
// geometry and an impostor sample differently) and keeps errors of shape, place and colour.
Image box_downsample(const Image& img, int factor);
// |a-b| per channel scaled by `gain`, opaque: for failure artefacts.
Image diff_image(const Image& a, const Image& b, float gain = 4.0f);
// Flips rows in place (GL readback is bottom row first).
void flip_rows(Image& img);

}  // namespace canopy::image
