// Internal to canopy_protocol: bounded JSON parsing and field checks shared by the client and
// server message parsers. A failed check throws CheckFailure, which never leaves the library:
// every public entry point catches it (see guarded()) and returns it as an Error.
#pragma once

#include "protocol/protocol.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <string_view>

namespace canopy::protocol::detail {

using json = nlohmann::json;

struct CheckFailure {
  Error error;
};

[[noreturn]] void fail(ErrorCode code, std::string field, std::string message);

// Size, nesting depth, syntax and number overflow; the result is a JSON object.
json parse_bounded(std::string_view text);

// Path helpers: join("limits", "max_width") == "limits.max_width"; index("pos", 1) == "pos[1]".
std::string join(std::string_view parent, std::string_view key);
std::string index(std::string_view parent, std::size_t i);

// The "type" member of a parsed message object: missing_field / bad_type.
std::string message_type(const json& object);

const json* find(const json& object, std::string_view key);
const json& need(const json& object, std::string_view key, std::string_view parent);

double number(const json& value, const std::string& path);
double number_in(const json& value, const std::string& path, double lo, double hi);
std::int64_t integer_in(const json& value, const std::string& path, std::int64_t lo,
                        std::int64_t hi);
std::string string_max(const json& value, const std::string& path, std::size_t max_bytes);
bool boolean(const json& value, const std::string& path);
const json& object(const json& value, const std::string& path);
Vec3 vec3(const json& value, const std::string& path, double limit);
Mode mode(const json& value, const std::string& path);

// Runs fn(), turning CheckFailure and any stray exception into an Error result.
template <class T, class Fn>
Result<T> guarded(Fn&& fn) noexcept {
  try {
    return Result<T>(fn());
  } catch (const CheckFailure& failure) {
    return Result<T>(failure.error);
  } catch (...) {
    return Result<T>(Error{ErrorCode::internal, "", "internal error while parsing"});
  }
}

}  // namespace canopy::protocol::detail
