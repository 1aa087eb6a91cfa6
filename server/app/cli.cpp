#include "cli.hpp"

#include <malloc.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <type_traits>

namespace canopy::app {

void keep_large_allocations() {
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
}

bool Args::parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0) {
      error_ = "unexpected argument '" + a + "' (try --help)";
      return false;
    }
    std::string name = a.substr(2), value;
    bool inline_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      inline_value = true;
    }
    if (flags_.count(name)) {
      if (inline_value) {
        error_ = "--" + name + " takes no value";
        return false;
      }
      set_.insert(name);
    } else if (valued_.count(name)) {
      if (!inline_value) {
        if (i + 1 >= argc) {
          error_ = "--" + name + " needs a value";
          return false;
        }
        value = argv[++i];
      }
      values_[name] = value;
    } else {
      error_ = "unknown option '--" + name + "' (try --help)";
      return false;
    }
  }
  return true;
}

std::string Args::str(const std::string& name, const std::string& def) const {
  auto it = values_.find(name);
  return it == values_.end() ? def : it->second;
}

namespace {

// Parses the whole of `text` with `parse` (strtod/strtoll-like) and checks [lo, hi].
template <class T, class Parse>
bool parse_in_range(const std::string& name, const std::string& text, T lo, T hi, const char* what,
                    Parse parse, T& out, std::string& error) {
  char* end = nullptr;
  errno = 0;
  const T v = parse(text.c_str(), &end);
  bool finite = true;
  if constexpr (std::is_floating_point_v<T>) finite = std::isfinite(v);
  if (text.empty() || *end != '\0' || errno == ERANGE || !finite) {
    error = "--" + name + ": '" + text + "' is not " + what;
    return false;
  }
  if (v < lo || v > hi) {
    error = "--" + name + ": " + text + " is outside [" + std::to_string(lo) + ", " +
            std::to_string(hi) + "]";
    return false;
  }
  out = v;
  return true;
}

}  // namespace

bool Args::number(const std::string& name, double lo, double hi, double& out) {
  auto it = values_.find(name);
  if (it == values_.end()) return true;
  return parse_in_range(name, it->second, lo, hi, "a number",
                        [](const char* s, char** e) { return std::strtod(s, e); }, out, error_);
}

bool Args::integer(const std::string& name, long long lo, long long hi, long long& out) {
  auto it = values_.find(name);
  if (it == values_.end()) return true;
  return parse_in_range(name, it->second, lo, hi, "an integer",
                        [](const char* s, char** e) { return std::strtoll(s, e, 10); }, out, error_);
}

}  // namespace canopy::app
