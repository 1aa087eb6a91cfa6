// Internal helper for the scene and keyframe loaders: typed, range-checked reads from a
// nlohmann::json tree that record the first error with its JSON path. Not a public API.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "scene/error.hpp"

namespace canopy::scene::detail {

using nlohmann::json;

std::string key_path(const std::string& parent, std::string_view key);
std::string index_path(const std::string& parent, std::size_t index);

// Parse text; on failure fill `err` (bad_json with line and column) and return false.
bool parse_json(const std::string& text, json& out, Error& err);

class Checker {
 public:
  const Error& error() const { return error_; }
  bool ok() const { return error_.code == ErrorCode::none; }
  bool fail(ErrorCode code, const std::string& path, const std::string& what);

  bool object(const json& v, const std::string& path);
  bool array(const json& v, const std::string& path);
  // Every key of `obj` must be in `allowed`.
  bool known_keys(const json& obj, const std::string& path,
                  std::initializer_list<std::string_view> allowed);
  // The member or nullptr; a missing required member is an error.
  const json* member(const json& obj, const std::string& path, std::string_view key, bool required);

  bool number(const json& v, const std::string& path, double lo, double hi, double& out);
  bool number(const json& v, const std::string& path, double lo, double hi, float& out);
  bool integer(const json& v, const std::string& path, std::uint64_t lo, std::uint64_t hi,
               std::uint64_t& out);
  bool boolean(const json& v, const std::string& path, bool& out);
  bool string(const json& v, const std::string& path, std::string& out);
  // Array of exactly n numbers, each in [lo, hi].
  bool numbers(const json& v, const std::string& path, std::size_t n, double lo, double hi,
               float* out);

 private:
  Error error_;
};

}  // namespace canopy::scene::detail
