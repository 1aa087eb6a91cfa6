// Binary frame header: fixed 48-byte little-endian layout (SPEC.md "Binary frames").
#include "protocol/protocol.hpp"

#include <cstring>

namespace canopy::protocol {

namespace {

// Byte offsets (SPEC.md table).
constexpr std::size_t kOffVersion = 4;
constexpr std::size_t kOffCodec = 5;
constexpr std::size_t kOffHeaderLength = 6;
constexpr std::size_t kOffFrameId = 8;
constexpr std::size_t kOffCameraSeq = 12;
constexpr std::size_t kOffWidth = 16;
constexpr std::size_t kOffHeight = 18;
constexpr std::size_t kOffRenderUs = 20;
constexpr std::size_t kOffEncodeUs = 24;
constexpr std::size_t kOffFlags = 28;
constexpr std::size_t kOffRecvUs = 32;
constexpr std::size_t kOffSendUs = 40;

template <class T>
void put_le(std::uint8_t* out, std::size_t offset, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    out[offset + i] = static_cast<std::uint8_t>(static_cast<std::uint64_t>(value) >> (8 * i));
  }
}

// Caller guarantees offset + sizeof(T) <= kFrameHeaderSize <= buffer size.
template <class T>
T get_le(const std::uint8_t* in, std::size_t offset) {
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) v |= std::uint64_t{in[offset + i]} << (8 * i);
  return static_cast<T>(v);
}

FrameHeader read_fields(const std::uint8_t* d) {
  FrameHeader h;
  h.version = d[kOffVersion];
  h.codec = d[kOffCodec];
  h.header_length = get_le<std::uint16_t>(d, kOffHeaderLength);
  h.frame_id = get_le<std::uint32_t>(d, kOffFrameId);
  h.camera_seq = get_le<std::uint32_t>(d, kOffCameraSeq);
  h.width = get_le<std::uint16_t>(d, kOffWidth);
  h.height = get_le<std::uint16_t>(d, kOffHeight);
  h.render_us = get_le<std::uint32_t>(d, kOffRenderUs);
  h.encode_us = get_le<std::uint32_t>(d, kOffEncodeUs);
  h.flags = d[kOffFlags];
  h.recv_us = get_le<std::uint64_t>(d, kOffRecvUs);
  h.send_us = get_le<std::uint64_t>(d, kOffSendUs);
  return h;
}

bool size_ok(std::uint16_t v) { return v >= kMinSize && v <= kMaxSize; }

}  // namespace

std::string_view to_string(HeaderError error) {
  switch (error) {
    case HeaderError::too_short: return "too_short";
    case HeaderError::bad_magic: return "bad_magic";
    case HeaderError::bad_version: return "bad_version";
    case HeaderError::bad_header_length: return "bad_header_length";
    case HeaderError::truncated: return "truncated";
    case HeaderError::bad_codec: return "bad_codec";
    case HeaderError::bad_size: return "bad_size";
  }
  return "unknown";
}

void encode_frame_header(const FrameHeader& h, std::uint8_t* out) {
  std::memset(out, 0, kFrameHeaderSize);
  std::memcpy(out, kFrameMagic.data(), kFrameMagic.size());
  out[kOffVersion] = h.version;
  out[kOffCodec] = h.codec;
  put_le<std::uint16_t>(out, kOffHeaderLength, kFrameHeaderSize);
  put_le(out, kOffFrameId, h.frame_id);
  put_le(out, kOffCameraSeq, h.camera_seq);
  put_le(out, kOffWidth, h.width);
  put_le(out, kOffHeight, h.height);
  put_le(out, kOffRenderUs, h.render_us);
  put_le(out, kOffEncodeUs, h.encode_us);
  out[kOffFlags] = h.flags;
  put_le(out, kOffRecvUs, h.recv_us);
  put_le(out, kOffSendUs, h.send_us);
}

std::array<std::uint8_t, kFrameHeaderSize> encode_frame_header(const FrameHeader& header) {
  std::array<std::uint8_t, kFrameHeaderSize> out{};
  encode_frame_header(header, out.data());
  return out;
}

HeaderResult decode_frame_header(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr || size < kFrameHeaderSize) return HeaderError::too_short;
  if (std::memcmp(data, kFrameMagic.data(), kFrameMagic.size()) != 0) {
    return HeaderError::bad_magic;
  }
  FrameHeader h = read_fields(data);
  if (h.version != kVersion) return HeaderError::bad_version;
  if (h.header_length < kFrameHeaderSize) return HeaderError::bad_header_length;
  if (h.header_length > size) return HeaderError::truncated;
  if (h.codec != static_cast<std::uint8_t>(Codec::jpeg)) return HeaderError::bad_codec;
  if (!size_ok(h.width) || !size_ok(h.height)) return HeaderError::bad_size;
  return DecodedHeader{h, h.header_length, size - h.header_length};
}

}  // namespace canopy::protocol
