// libFuzzer: protocol::decode_frame_header. The input is copied into an exact-size heap buffer
// so ASan catches any read past the end. A decoded header must describe the whole buffer and
// re-encode to bytes that decode to the same fields.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <variant>

#include "protocol/protocol.hpp"

namespace {

bool same(const canopy::protocol::FrameHeader& a, const canopy::protocol::FrameHeader& b) {
  return a.version == b.version && a.codec == b.codec && a.frame_id == b.frame_id &&
         a.camera_seq == b.camera_seq && a.width == b.width && a.height == b.height &&
         a.render_us == b.render_us && a.encode_us == b.encode_us && a.recv_us == b.recv_us &&
         a.send_us == b.send_us && a.flags == b.flags;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace p = canopy::protocol;
  std::unique_ptr<std::uint8_t[]> buf(new std::uint8_t[size ? size : 1]);
  if (size) std::memcpy(buf.get(), data, size);
  const p::HeaderResult r = p::decode_frame_header(size ? buf.get() : nullptr, size);
  const auto* d = std::get_if<p::DecodedHeader>(&r);
  if (!d) return 0;
  if (d->payload_offset + d->payload_size != size || d->payload_offset < p::kFrameHeaderSize)
    __builtin_trap();
  const auto bytes = p::encode_frame_header(d->header);
  const p::HeaderResult back = p::decode_frame_header(bytes.data(), bytes.size());
  const auto* e = std::get_if<p::DecodedHeader>(&back);
  if (!e || !same(e->header, d->header) || e->payload_size != 0) __builtin_trap();
  return 0;
}
