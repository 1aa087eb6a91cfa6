#include "jpeg.hpp"

#include <turbojpeg.h>

#include <algorithm>

namespace canopy::codec {

JpegEncoder::JpegEncoder() : handle_(tjInitCompress()) {}
JpegEncoder::~JpegEncoder() {
  if (handle_) tjDestroy(handle_);
}

bool JpegEncoder::encode(const uint8_t* rgba, int width, int height, int quality, bool bottom_up,
                         std::vector<uint8_t>& out) {
  if (!handle_) {
    error_ = "turbojpeg: no compressor";
    return false;
  }
  if (!rgba || width <= 0 || height <= 0) {
    error_ = "jpeg encode: empty image";
    return false;
  }
  const unsigned long bound = tjBufSize(width, height, TJSAMP_420);
  out.resize(bound);
  unsigned char* dst = out.data();
  unsigned long size = bound;
  const int flags = TJFLAG_NOREALLOC | TJFLAG_FASTDCT | (bottom_up ? TJFLAG_BOTTOMUP : 0);
  if (tjCompress2(handle_, rgba, width, 0, height, TJPF_RGBA, &dst, &size, TJSAMP_420,
                  std::clamp(quality, 1, 100), flags) != 0) {
    error_ = std::string("jpeg encode: ") + tjGetErrorStr2(handle_);
    out.clear();
    return false;
  }
  out.resize(size);
  return true;
}

JpegDecoder::JpegDecoder() : handle_(tjInitDecompress()) {}
JpegDecoder::~JpegDecoder() {
  if (handle_) tjDestroy(handle_);
}

bool JpegDecoder::header(std::span<const uint8_t> jpeg, int& width, int& height) {
  int subsamp = 0, colorspace = 0;
  if (!handle_ || jpeg.empty() ||
      tjDecompressHeader3(handle_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), &width,
                          &height, &subsamp, &colorspace) != 0) {
    error_ = std::string("jpeg header: ") + (handle_ ? tjGetErrorStr2(handle_) : "no decompressor");
    return false;
  }
  return true;
}

bool JpegDecoder::decode(std::span<const uint8_t> jpeg, int& width, int& height,
                         std::vector<uint8_t>& rgba) {
  if (!header(jpeg, width, height)) return false;
  rgba.resize(size_t(width) * height * 4);
  if (tjDecompress2(handle_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), rgba.data(),
                    width, 0, height, TJPF_RGBA, TJFLAG_FASTDCT) != 0) {
    error_ = std::string("jpeg decode: ") + tjGetErrorStr2(handle_);
    return false;
  }
  return true;
}

}  // namespace canopy::codec
