// Binary frame header: layout, round trip, bounds on decode.
#include "protocol/protocol.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

namespace canopy::protocol {
namespace {

FrameHeader sample() {
  FrameHeader h;
  h.frame_id = 0x01020304;
  h.camera_seq = 0xA0B0C0D0;
  h.width = 1024;
  h.height = 768;
  h.render_us = 9000;
  h.encode_us = 1500;
  h.recv_us = 0x1122334455667788ULL;
  h.send_us = 0x0102030405060708ULL;
  h.flags = kFlagRefined | kFlagTrueGeometry;
  return h;
}

TEST(FrameHeader, LayoutIsLittleEndianAt48Bytes) {
  auto b = encode_frame_header(sample());
  EXPECT_EQ(std::memcmp(b.data(), "CNPY", 4), 0);
  EXPECT_EQ(b[4], 1);   // version
  EXPECT_EQ(b[5], 1);   // codec JPEG
  EXPECT_EQ(b[6], 48);  // header length, u16 LE
  EXPECT_EQ(b[7], 0);
  EXPECT_EQ(b[8], 0x04);  // frame id LE
  EXPECT_EQ(b[11], 0x01);
  EXPECT_EQ(b[12], 0xD0);  // camera seq LE
  EXPECT_EQ(b[16], 0x00);  // width 1024 = 0x0400
  EXPECT_EQ(b[17], 0x04);
  EXPECT_EQ(b[28], 0x03);  // flags
  EXPECT_EQ(b[29] | b[30] | b[31], 0);  // reserved
  EXPECT_EQ(b[32], 0x88);  // recv_us LE
  EXPECT_EQ(b[39], 0x11);
  EXPECT_EQ(b[40], 0x08);  // send_us LE
  EXPECT_EQ(b[47], 0x01);
}

TEST(FrameHeader, RoundTripWithPayload) {
  const FrameHeader h = sample();
  std::vector<std::uint8_t> frame(kFrameHeaderSize + 5, 0xEE);
  encode_frame_header(h, frame.data());
  auto r = decode_frame_header(frame.data(), frame.size());
  ASSERT_TRUE(std::holds_alternative<DecodedHeader>(r));
  const auto& d = std::get<DecodedHeader>(r);
  EXPECT_EQ(d.header.frame_id, h.frame_id);
  EXPECT_EQ(d.header.camera_seq, h.camera_seq);
  EXPECT_EQ(d.header.width, h.width);
  EXPECT_EQ(d.header.height, h.height);
  EXPECT_EQ(d.header.render_us, h.render_us);
  EXPECT_EQ(d.header.encode_us, h.encode_us);
  EXPECT_EQ(d.header.recv_us, h.recv_us);
  EXPECT_EQ(d.header.send_us, h.send_us);
  EXPECT_EQ(d.header.flags, h.flags);
  EXPECT_EQ(d.payload_offset, kFrameHeaderSize);
  EXPECT_EQ(d.payload_size, 5u);
}

TEST(FrameHeader, EncodeForcesHeaderLength48) {
  FrameHeader h = sample();
  h.header_length = 200;
  auto b = encode_frame_header(h);
  EXPECT_EQ(b[6], 48);
  EXPECT_EQ(b[7], 0);
}

TEST(FrameHeader, EveryTruncationIsTooShort) {
  auto b = encode_frame_header(sample());
  for (std::size_t n = 0; n < kFrameHeaderSize; ++n) {
    // Exact-size heap copies so AddressSanitizer catches any read past the end.
    std::vector<std::uint8_t> part(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n));
    auto r = decode_frame_header(part.empty() ? nullptr : part.data(), n);
    ASSERT_TRUE(std::holds_alternative<HeaderError>(r)) << n;
    EXPECT_EQ(std::get<HeaderError>(r), HeaderError::too_short) << n;
  }
}

TEST(FrameHeader, NullWithSizeIsTooShortNotACrash) {
  auto r = decode_frame_header(nullptr, 100);
  ASSERT_TRUE(std::holds_alternative<HeaderError>(r));
  EXPECT_EQ(std::get<HeaderError>(r), HeaderError::too_short);
}

TEST(FrameHeader, LongerHeaderLengthSkipsFutureFieldsButNotPastTheBuffer) {
  std::vector<std::uint8_t> frame(64, 0);
  encode_frame_header(sample(), frame.data());
  frame[6] = 60;  // header_length 60: 12 future bytes, then 4 payload bytes
  auto r = decode_frame_header(frame.data(), frame.size());
  ASSERT_TRUE(std::holds_alternative<DecodedHeader>(r));
  EXPECT_EQ(std::get<DecodedHeader>(r).payload_offset, 60u);
  EXPECT_EQ(std::get<DecodedHeader>(r).payload_size, 4u);
  frame[6] = 65;
  r = decode_frame_header(frame.data(), frame.size());
  ASSERT_TRUE(std::holds_alternative<HeaderError>(r));
  EXPECT_EQ(std::get<HeaderError>(r), HeaderError::truncated);
}

TEST(FrameHeader, RandomBytesNeverReadOutOfBounds) {
  std::mt19937 rng(7);
  const auto valid = encode_frame_header(sample());
  int accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<std::uint8_t> buf(static_cast<std::size_t>(i % 90));
    for (std::size_t k = 0; k < buf.size(); ++k) buf[k] = k < valid.size() ? valid[k] : 0;
    for (int k = 0; k < 3 && !buf.empty(); ++k) {
      buf[rng() % buf.size()] = static_cast<std::uint8_t>(rng());
    }
    auto r = decode_frame_header(buf.data(), buf.size());
    if (const auto* d = std::get_if<DecodedHeader>(&r)) {
      ++accepted;
      ASSERT_EQ(d->payload_offset + d->payload_size, buf.size());
    }
  }
  EXPECT_GT(accepted, 0);
}

TEST(FrameHeader, ErrorNamesAreDistinct) {
  EXPECT_EQ(to_string(HeaderError::too_short), "too_short");
  EXPECT_EQ(to_string(HeaderError::bad_size), "bad_size");
  EXPECT_NE(to_string(HeaderError::bad_magic), to_string(HeaderError::bad_version));
}

}  // namespace
}  // namespace canopy::protocol
