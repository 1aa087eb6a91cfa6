#include "scene/json_check.hpp"

#include <cmath>
#include <sstream>

namespace canopy::scene::detail {

std::string key_path(const std::string& parent, std::string_view key) {
  return parent.empty() ? std::string(key) : parent + "." + std::string(key);
}

std::string index_path(const std::string& parent, std::size_t index) {
  return parent + "[" + std::to_string(index) + "]";
}

namespace {

std::string type_name(const json& v) {
  return v.type_name();
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void line_column(const std::string& text, std::size_t byte, std::size_t& line,
                 std::size_t& column) {
  line = 1;
  column = 1;
  const std::size_t end = byte > 0 ? std::min(byte - 1, text.size()) : 0;
  for (std::size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
}

}  // namespace

bool parse_json(const std::string& text, json& out, Error& err) {
  try {
    out = json::parse(text);
    return true;
  } catch (const json::parse_error& e) {
    std::size_t line = 0;
    std::size_t column = 0;
    line_column(text, e.byte, line, column);
    std::string what = e.what();
    // nlohmann's text after "...: " is the useful part ("syntax error while parsing ...").
    const auto colon = what.find(": ");
    if (colon != std::string::npos) what = what.substr(colon + 2);
    err = {ErrorCode::bad_json, "",
           "bad JSON at line " + std::to_string(line) + ", column " + std::to_string(column) +
               ": " + what};
    return false;
  } catch (const json::exception& e) {  // e.g. out_of_range.406: "number overflow parsing '1e999'"
    err = {ErrorCode::not_finite, "", std::string("bad JSON: number is not finite: ") + e.what()};
    return false;
  }
}

bool Checker::fail(ErrorCode code, const std::string& path, const std::string& what) {
  if (ok()) error_ = {code, path, (path.empty() ? std::string("(root)") : path) + ": " + what};
  return false;
}

bool Checker::object(const json& v, const std::string& path) {
  if (v.is_object()) return true;
  return fail(ErrorCode::wrong_type, path, "expected an object, got " + type_name(v));
}

bool Checker::array(const json& v, const std::string& path) {
  if (v.is_array()) return true;
  return fail(ErrorCode::wrong_type, path, "expected an array, got " + type_name(v));
}

bool Checker::known_keys(const json& obj, const std::string& path,
                         std::initializer_list<std::string_view> allowed) {
  for (const auto& item : obj.items()) {
    bool known = false;
    for (auto a : allowed) known = known || a == item.key();
    if (!known) return fail(ErrorCode::unknown_key, key_path(path, item.key()), "unknown key");
  }
  return true;
}

const json* Checker::member(const json& obj, const std::string& path, std::string_view key,
                            bool required) {
  const auto it = obj.find(std::string(key));
  if (it != obj.end()) return &*it;
  if (required) fail(ErrorCode::missing_key, key_path(path, key), "required key missing");
  return nullptr;
}

bool Checker::number(const json& v, const std::string& path, double lo, double hi, double& out) {
  if (!v.is_number())
    return fail(ErrorCode::wrong_type, path, "expected a number, got " + type_name(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) return fail(ErrorCode::not_finite, path, "number is not finite");
  if (d < lo || d > hi)
    return fail(ErrorCode::out_of_range, path,
                "out of range: " + num(d) + " not in [" + num(lo) + ", " + num(hi) + "]");
  out = d;
  return true;
}

bool Checker::number(const json& v, const std::string& path, double lo, double hi, float& out) {
  double d = 0.0;
  if (!number(v, path, lo, hi, d)) return false;
  out = static_cast<float>(d);
  return true;
}

bool Checker::integer(const json& v, const std::string& path, std::uint64_t lo, std::uint64_t hi,
                      std::uint64_t& out) {
  if (v.is_number_float()) {
    if (!std::isfinite(v.get<double>()))
      return fail(ErrorCode::not_finite, path, "number is not finite");
    return fail(ErrorCode::wrong_type, path, "expected an integer, got a fractional number");
  }
  if (!v.is_number_integer())
    return fail(ErrorCode::wrong_type, path, "expected an integer, got " + type_name(v));
  const std::string range = " not in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (v.is_number_unsigned()) {
    out = v.get<std::uint64_t>();
  } else {
    const auto s = v.get<std::int64_t>();
    if (s < 0)
      return fail(ErrorCode::out_of_range, path, "out of range: " + std::to_string(s) + range);
    out = static_cast<std::uint64_t>(s);
  }
  if (out < lo || out > hi)
    return fail(ErrorCode::out_of_range, path, "out of range: " + std::to_string(out) + range);
  return true;
}

bool Checker::boolean(const json& v, const std::string& path, bool& out) {
  if (!v.is_boolean())
    return fail(ErrorCode::wrong_type, path, "expected a boolean, got " + type_name(v));
  out = v.get<bool>();
  return true;
}

bool Checker::string(const json& v, const std::string& path, std::string& out) {
  if (!v.is_string())
    return fail(ErrorCode::wrong_type, path, "expected a string, got " + type_name(v));
  out = v.get<std::string>();
  if (out.empty()) return fail(ErrorCode::out_of_range, path, "empty string");
  return true;
}

bool Checker::numbers(const json& v, const std::string& path, std::size_t n, double lo, double hi,
                      float* out) {
  if (!v.is_array() || v.size() != n)
    return fail(ErrorCode::wrong_type, path,
                "expected an array of " + std::to_string(n) + " numbers, got " +
                    (v.is_array() ? std::to_string(v.size()) + " elements" : type_name(v)));
  for (std::size_t i = 0; i < n; ++i)
    if (!number(v[i], index_path(path, i), lo, hi, out[i])) return false;
  return true;
}

}  // namespace canopy::scene::detail
