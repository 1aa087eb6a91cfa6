#include "json_check.hpp"

#include <cmath>
#include <utility>

namespace canopy::protocol::detail {

void fail(ErrorCode code, std::string field, std::string message) {
  throw CheckFailure{Error{code, std::move(field), std::move(message)}};
}

namespace {

// Deepest [ / { nesting outside strings. Stops counting once past the limit.
int nesting_depth(std::string_view text) {
  int depth = 0;
  int deepest = 0;
  bool in_string = false;
  bool escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
      if (deepest > kMaxDepth) break;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

json parse_bounded(std::string_view text) {
  if (text.size() > kMaxTextBytes) {
    fail(ErrorCode::too_large, "", "message is larger than 65536 bytes");
  }
  if (nesting_depth(text) > kMaxDepth) {
    fail(ErrorCode::bad_json, "", "JSON nested deeper than 16 levels");
  }
  if (text.substr(0, 3) == "\xEF\xBB\xBF") {  // the parser would skip it; JSON.parse does not
    fail(ErrorCode::bad_json, "", "byte-order mark before JSON");
  }
  if (text.find('\0') != std::string_view::npos) {  // nlohmann would stop reading at a NUL
    fail(ErrorCode::bad_json, "", "NUL byte in message");
  }
  json value;
  try {
    value = json::parse(text.begin(), text.end());
  } catch (const json::out_of_range&) {
    fail(ErrorCode::not_finite, "", "a number overflows to infinity");
  } catch (const json::exception&) {
    fail(ErrorCode::bad_json, "", "not valid JSON (UTF-8)");
  }
  if (!value.is_object()) fail(ErrorCode::bad_json, "", "message must be a JSON object");
  return value;
}

std::string join(std::string_view parent, std::string_view key) {
  if (parent.empty()) return std::string(key);
  std::string path(parent);
  path += '.';
  path += key;
  return path;
}

std::string index(std::string_view parent, std::size_t i) {
  return std::string(parent) + "[" + std::to_string(i) + "]";
}

std::string message_type(const json& object) {
  const json& type = need(object, "type", "");
  if (!type.is_string()) fail(ErrorCode::bad_type, "type", "'type' must be a string");
  return type.get<std::string>();
}

const json* find(const json& object, std::string_view key) {
  auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

const json& need(const json& object, std::string_view key, std::string_view parent) {
  const json* value = find(object, key);
  if (value == nullptr) {
    std::string path = join(parent, key);
    fail(ErrorCode::missing_field, path, "missing required field '" + path + "'");
  }
  return *value;
}

double number(const json& value, const std::string& path) {
  if (!value.is_number()) fail(ErrorCode::bad_type, path, "'" + path + "' must be a number");
  double d = value.get<double>();
  if (!std::isfinite(d)) fail(ErrorCode::not_finite, path, "'" + path + "' must be finite");
  return d;
}

double number_in(const json& value, const std::string& path, double lo, double hi) {
  double d = number(value, path);
  if (d < lo || d > hi) fail(ErrorCode::out_of_range, path, "'" + path + "' is out of range");
  return d;
}

std::int64_t integer_in(const json& value, const std::string& path, std::int64_t lo,
                        std::int64_t hi) {
  const std::string range = "'" + path + "' must be an integer in " + std::to_string(lo) +
                            ".." + std::to_string(hi);
  if (value.is_number_unsigned()) {
    auto u = value.get<std::uint64_t>();
    bool below = lo > 0 && u < static_cast<std::uint64_t>(lo);
    if (below || u > static_cast<std::uint64_t>(hi)) fail(ErrorCode::out_of_range, path, range);
    return static_cast<std::int64_t>(u);
  }
  if (value.is_number_integer()) {
    auto i = value.get<std::int64_t>();
    if (i < lo || i > hi) fail(ErrorCode::out_of_range, path, range);
    return i;
  }
  double d = number(value, path);  // floats: integral values are accepted (JS cannot tell 1.0)
  if (d != std::floor(d)) fail(ErrorCode::bad_type, path, range);
  if (d < static_cast<double>(lo) || d > static_cast<double>(hi)) {
    fail(ErrorCode::out_of_range, path, range);
  }
  return static_cast<std::int64_t>(d);
}

std::string string_max(const json& value, const std::string& path, std::size_t max_bytes) {
  if (!value.is_string()) fail(ErrorCode::bad_type, path, "'" + path + "' must be a string");
  const auto& s = value.get_ref<const std::string&>();
  if (s.size() > max_bytes) {
    fail(ErrorCode::out_of_range, path,
         "'" + path + "' is longer than " + std::to_string(max_bytes) + " bytes");
  }
  return s;
}

bool boolean(const json& value, const std::string& path) {
  if (!value.is_boolean()) fail(ErrorCode::bad_type, path, "'" + path + "' must be a boolean");
  return value.get<bool>();
}

const json& object(const json& value, const std::string& path) {
  if (!value.is_object()) fail(ErrorCode::bad_type, path, "'" + path + "' must be an object");
  return value;
}

Vec3 vec3(const json& value, const std::string& path, double limit) {
  if (!value.is_array() || value.size() != 3) {
    fail(ErrorCode::bad_type, path, "'" + path + "' must be an array of 3 numbers");
  }
  Vec3 v{};
  for (std::size_t i = 0; i < 3; ++i) v[i] = number_in(value[i], index(path, i), -limit, limit);
  return v;
}

Mode mode(const json& value, const std::string& path) {
  std::string s = string_max(value, path, kMaxShortStringBytes);
  if (s == "impostor") return Mode::impostor;
  if (s == "true") return Mode::true_geometry;
  fail(ErrorCode::out_of_range, path, "'" + path + "' must be \"impostor\" or \"true\"");
}

}  // namespace canopy::protocol::detail
