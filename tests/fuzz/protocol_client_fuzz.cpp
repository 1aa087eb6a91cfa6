// libFuzzer: protocol::parse_client_message on arbitrary bytes. A message that parses must
// serialize to text that parses again to the same message type (round trip).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "protocol/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace p = canopy::protocol;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto r = p::parse_client_message(text);
  if (!r.ok()) return 0;
  const auto again = p::parse_client_message(p::serialize(r.value()));
  if (!again.ok() || again.value().index() != r.value().index()) __builtin_trap();
  return 0;
}
