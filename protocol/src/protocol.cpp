#include "protocol/protocol.hpp"

#include <cmath>

namespace canopy::protocol {

namespace {

constexpr std::array<std::string_view, kErrorCodeCount> kErrorNames{
    "bad_json",        "unknown_type",        "missing_field", "bad_type",
    "out_of_range",    "not_finite",          "too_large",     "hello_required",
    "duplicate_hello", "version_unsupported", "rate_limited",  "server_full",
    "unauthorized",    "binary_not_allowed",  "internal",
};

Error range_error(std::string field, int lo, int hi) {
  std::string message = "'" + field + "' must be in " + std::to_string(lo) + ".." +
                        std::to_string(hi) + " on this server";
  return Error{ErrorCode::out_of_range, std::move(field), std::move(message)};
}

std::optional<Error> check_int(std::optional<int> v, const char* field, int lo, int hi) {
  if (v && (*v < lo || *v > hi)) return range_error(field, lo, hi);
  return std::nullopt;
}

}  // namespace

std::string_view to_string(ErrorCode code) {
  auto i = static_cast<std::size_t>(code);
  return i < kErrorNames.size() ? kErrorNames[i] : std::string_view("internal");
}

std::optional<ErrorCode> error_code_from_string(std::string_view name) {
  for (std::size_t i = 0; i < kErrorNames.size(); ++i) {
    if (kErrorNames[i] == name) return static_cast<ErrorCode>(i);
  }
  return std::nullopt;
}

ErrorPolicy error_policy(ErrorCode code) {
  switch (code) {
    case ErrorCode::too_large: return {true, CloseCode::too_big};
    case ErrorCode::binary_not_allowed: return {true, CloseCode::unsupported_data};
    case ErrorCode::version_unsupported:
    case ErrorCode::unauthorized: return {true, CloseCode::policy};
    case ErrorCode::server_full: return {true, CloseCode::try_again_later};
    case ErrorCode::internal: return {true, CloseCode::internal_error};
    default: return {false, CloseCode::policy};
  }
}

std::string_view to_string(Mode mode) {
  return mode == Mode::true_geometry ? "true" : "impostor";
}

double normalize_yaw(double degrees) {
  double r = std::fmod(degrees, 360.0);  // exact for finite input, in (-360, 360)
  if (r >= 180.0) r -= 360.0;
  if (r < -180.0) r += 360.0;
  return r;
}

std::optional<ErrorCode> check_sequence(bool hello_seen, const ClientMessage& message) {
  bool is_hello = std::holds_alternative<Hello>(message);
  if (!hello_seen && !is_hello) return ErrorCode::hello_required;
  if (hello_seen && is_hello) return ErrorCode::duplicate_hello;
  return std::nullopt;
}

std::optional<Error> check_limits(const Hello& hello, const Limits& limits) {
  if (auto e = check_int(hello.width, "width", limits.min_width, limits.max_width)) return e;
  return check_int(hello.height, "height", limits.min_height, limits.max_height);
}

std::optional<Error> check_limits(const Settings& settings, const Limits& limits) {
  if (auto e = check_int(settings.width, "width", limits.min_width, limits.max_width)) return e;
  if (auto e = check_int(settings.height, "height", limits.min_height, limits.max_height)) {
    return e;
  }
  if (auto e = check_int(settings.quality, "quality", limits.min_quality, limits.max_quality)) {
    return e;
  }
  if (settings.target_fps && (*settings.target_fps < limits.min_target_fps ||
                              *settings.target_fps > limits.max_target_fps)) {
    return Error{ErrorCode::out_of_range, "target_fps", "'target_fps' is out of range on this server"};
  }
  return std::nullopt;
}

}  // namespace canopy::protocol
