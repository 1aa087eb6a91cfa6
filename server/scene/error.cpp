#include "scene/error.hpp"

namespace canopy::scene {

std::string_view to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::none:
      return "none";
    case ErrorCode::io:
      return "io";
    case ErrorCode::bad_json:
      return "bad_json";
    case ErrorCode::unknown_key:
      return "unknown_key";
    case ErrorCode::missing_key:
      return "missing_key";
    case ErrorCode::wrong_type:
      return "wrong_type";
    case ErrorCode::out_of_range:
      return "out_of_range";
    case ErrorCode::not_finite:
      return "not_finite";
    case ErrorCode::empty_species:
      return "empty_species";
    case ErrorCode::duplicate_name:
      return "duplicate_name";
    case ErrorCode::unknown_preset:
      return "unknown_preset";
    case ErrorCode::total_out_of_range:
      return "total_out_of_range";
    case ErrorCode::not_increasing:
      return "not_increasing";
    case ErrorCode::needs_other_key:
      return "needs_other_key";
    case ErrorCode::bad_path:
      return "bad_path";
  }
  return "unknown";
}

}  // namespace canopy::scene
