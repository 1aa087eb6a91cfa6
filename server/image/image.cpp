#include "image.hpp"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <unistd.h>

namespace canopy::image {

namespace OIIO = OIIO_NAMESPACE;

bool write_image(const Image& img, const std::string& path, std::string& error) {
  if (img.width <= 0 || img.height <= 0 || img.pixels.size() != size_t(img.width) * img.height * 4) {
    error = "write_image: empty or malformed image";
    return false;
  }
  const std::filesystem::path target(path);
  const std::string ext = target.extension().string();
  const std::string tmp = path + ".tmp" + std::to_string(::getpid()) + ext;
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    error = "write_image: no writer for '" + path + "': " + OIIO::geterror();
    return false;
  }
  OIIO::ImageSpec spec(img.width, img.height, 4,
                       ext == ".exr" ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::UINT8);
  if (!out->open(tmp, spec) ||
      !out->write_image(OIIO::TypeDesc::UINT8, img.pixels.data()) || !out->close()) {
    error = "write_image: cannot write '" + path + "': " + out->geterror();
    std::remove(tmp.c_str());
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, target, ec);
  if (ec) {
    error = "write_image: cannot rename into '" + path + "': " + ec.message();
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

bool read_image(const std::string& path, Image& out, std::string& error) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    error = "read_image: cannot open '" + path + "': " + OIIO::geterror();
    return false;
  }
  const OIIO::ImageSpec& spec = in->spec();
  const int channels = spec.nchannels;
  std::vector<uint8_t> raw(size_t(spec.width) * spec.height * channels);
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, raw.data())) {
    error = "read_image: cannot read '" + path + "': " + in->geterror();
    return false;
  }
  out = Image(spec.width, spec.height);
  for (size_t i = 0; i < size_t(spec.width) * spec.height; ++i) {
    for (int c = 0; c < 4; ++c) {
      uint8_t v = c == 3 ? 255 : 0;
      if (c < channels) v = raw[i * channels + c];
      else if (c < 3 && channels < 3) v = raw[i * channels];  // grey
      out.pixels[i * 4 + c] = v;
    }
  }
  return true;
}

Comparison compare(const Image& a, const Image& b) {
  Comparison c;
  c.same_size = a.width == b.width && a.height == b.height && a.width > 0 && a.height > 0;
  if (!c.same_size) return c;
  double sq = 0, sum = 0;
  int mx = 0;
  const size_t n = size_t(a.width) * a.height;
  for (size_t i = 0; i < n; ++i) {
    for (int ch = 0; ch < 3; ++ch) {
      const int d = std::abs(int(a.pixels[i * 4 + ch]) - int(b.pixels[i * 4 + ch]));
      sq += double(d) * d;
      sum += d;
      mx = std::max(mx, d);
    }
  }
  const double mse = sq / double(n * 3);
  c.psnr_db = mse <= 0 ? 99.0 : std::min(99.0, 10.0 * std::log10(255.0 * 255.0 / mse));
  c.max_abs = mx;
  c.mean_abs = sum / double(n * 3);
  return c;
}

Image box_downsample(const Image& img, int factor) {
  if (factor <= 1 || img.width <= 0 || img.height <= 0) return img;
  const int w = (img.width + factor - 1) / factor, h = (img.height + factor - 1) / factor;
  Image out(w, h);
  for (int by = 0; by < h; ++by) {
    const int y1 = std::min(img.height, (by + 1) * factor);
    for (int bx = 0; bx < w; ++bx) {
      const int x1 = std::min(img.width, (bx + 1) * factor);
      unsigned sum[4] = {0, 0, 0, 0}, n = 0;
      for (int y = by * factor; y < y1; ++y) {
        const uint8_t* p = img.row(y) + bx * factor * 4;
        for (int x = bx * factor; x < x1; ++x, p += 4, ++n)
          for (int ch = 0; ch < 4; ++ch) sum[ch] += p[ch];
      }
      uint8_t* q = out.row(by) + bx * 4;
      for (int ch = 0; ch < 4; ++ch) q[ch] = uint8_t((sum[ch] + n / 2) / n);
    }
  }
  return out;
}

Image diff_image(const Image& a, const Image& b, float gain) {
  const int w = std::min(a.width, b.width), h = std::min(a.height, b.height);
  Image d(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const uint8_t* pa = a.row(y) + x * 4;
      const uint8_t* pb = b.row(y) + x * 4;
      uint8_t* pd = d.row(y) + x * 4;
      for (int ch = 0; ch < 3; ++ch) {
        const float v = std::abs(float(pa[ch]) - float(pb[ch])) * gain;
        pd[ch] = uint8_t(std::min(255.0f, v));
      }
      pd[3] = 255;
    }
  }
  return d;
}

void flip_rows(Image& img) {
  std::vector<uint8_t> tmp(size_t(img.width) * 4);
  for (int y = 0; y < img.height / 2; ++y) {
    uint8_t* top = img.row(y);
    uint8_t* bottom = img.row(img.height - 1 - y);
    std::memcpy(tmp.data(), top, tmp.size());
    std::memcpy(top, bottom, tmp.size());
    std::memcpy(bottom, tmp.data(), tmp.size());
  }
}

}  // namespace canopy::image
