// libFuzzer: protocol::parse_server_message on arbitrary bytes, with the same round trip as
// the client parser (a parsed message re-serializes to text of the same type).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "protocol/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace p = canopy::protocol;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto r = p::parse_server_message(text);
  if (!r.ok()) return 0;
  const auto again = p::parse_server_message(p::serialize(r.value()));
  if (!again.ok() || again.value().index() != r.value().index()) __builtin_trap();
  return 0;
}
