// Named error codes shared by the scene-file and keyframe-file loaders.
// Tests assert the code; the message is one line that starts with the JSON path
// ("species[0].cont: unknown key"). Plain values, any thread.
#pragma once

#include <string>
#include <string_view>

namespace canopy::scene {

enum class ErrorCode {
  none,
  io,                  // file missing or unreadable
  bad_json,            // syntax error (message carries line and column)
  unknown_key,         // a key the schema does not know
  missing_key,         // a required key is absent
  wrong_type,          // e.g. a string where a number is expected
  out_of_range,        // number outside its allowed range (or min > max)
  not_finite,          // NaN or infinity
  empty_species,       // "species" is an empty list
  duplicate_name,      // two species share a name
  unknown_preset,      // preset not in the caller's list
  total_out_of_range,  // sum of counts over all species too large
  not_increasing,      // keyframe times not strictly increasing
  bad_path,            // camera path name/file not usable
  needs_other_key,     // a key whose value needs another key's (e.g. shadows without draw)
};

// Stable identifier, e.g. "unknown_key".
std::string_view to_string(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::none;
  std::string path;     // JSON path, "" for the document root
  std::string message;  // "<path>: <what>", one line
  explicit operator bool() const { return code != ErrorCode::none; }
};

}  // namespace canopy::scene
