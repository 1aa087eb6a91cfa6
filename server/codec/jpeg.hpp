// canopy::codec — JPEG encode/decode of RGBA8 frames through libjpeg-turbo's TurboJPEG.
//
// PURPOSE
//   The per-frame encode of the streaming server (and the decode that test clients and
//   canopy-load --verify use). 4:2:0 chroma, quality 1..100, optional bottom-up input so GL
//   readback needs no row flip.
// USAGE
//   JpegEncoder enc;                       // one per thread: handles are not shared
//   std::vector<uint8_t> jpg;
//   if (!enc.encode(px, w, h, 80, /*bottom_up=*/true, jpg)) log(enc.error());
//   JpegDecoder dec; int w, h; std::vector<uint8_t> rgba;  dec.decode(jpg, w, h, rgba);
// DOES NOT
//   Pace, queue or send frames (stream/ does), or keep more than the output buffer it is given.
// THREADING
//   An encoder/decoder object belongs to one thread at a time; use one per encoder-pool worker.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace canopy::codec {

class JpegEncoder {
 public:
  JpegEncoder();
  ~JpegEncoder();
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;

  // rgba: width*height*4 bytes. quality is clamped to [1,100]. Returns false on failure.
  bool encode(const uint8_t* rgba, int width, int height, int quality, bool bottom_up,
              std::vector<uint8_t>& out);
  const std::string& error() const { return error_; }

 private:
  void* handle_ = nullptr;
  std::string error_;
};

class JpegDecoder {
 public:
  JpegDecoder();
  ~JpegDecoder();
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;

  // Reads only the header (size) — cheap.
  bool header(std::span<const uint8_t> jpeg, int& width, int& height);
  // Decodes to RGBA8, top row first.
  bool decode(std::span<const uint8_t> jpeg, int& width, int& height, std::vector<uint8_t>& rgba);
  const std::string& error() const { return error_; }

 private:
  void* handle_ = nullptr;
  std::string error_;
};

}  // namespace canopy::codec
