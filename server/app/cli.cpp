#include "cli.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace canopy::app {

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

bool Args::number(const std::string& name, double lo, double hi, double& out) {
  auto it = values_.find(name);
  if (it == values_.end()) return true;
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (it->second.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
    error_ = "--" + name + ": '" + it->second + "' is not a number";
    return false;
  }
  if (v < lo || v > hi) {
    error_ = "--" + name + ": " + it->second + " is outside [" + std::to_string(lo) + ", " +
             std::to_string(hi) + "]";
    return false;
  }
  out = v;
  return true;
}

bool Args::integer(const std::string& name, long long lo, long long hi, long long& out) {
  auto it = values_.find(name);
  if (it == values_.end()) return true;
  const char* s = it->second.c_str();
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s, &end, 10);
  if (it->second.empty() || *end != '\0' || errno == ERANGE) {
    error_ = "--" + name + ": '" + it->second + "' is not an integer";
    return false;
  }
  if (v < lo || v > hi) {
    error_ = "--" + name + ": " + it->second + " is outside [" + std::to_string(lo) + ", " +
             std::to_string(hi) + "]";
    return false;
  }
  out = v;
  return true;
}

}  // namespace canopy::app
