// canopy::app::Args — strict command-line parsing shared by the executables.
// Every flag is --name VALUE (or --name=VALUE) or a boolean --name; numbers are parsed whole
// ("12x" is an error); unknown flags are errors. Errors are one line for stderr; the caller
// exits with kExitUsage (2). Single-threaded, used in main() only.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace canopy::app {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitIo = 3;

class Args {
 public:
  // `valued`: flags that take a value; `flags`: booleans.
  Args(std::set<std::string> valued, std::set<std::string> flags)
      : valued_(std::move(valued)), flags_(std::move(flags)) {}
  bool parse(int argc, char** argv);  // false: see error()
  const std::string& error() const { return error_; }

  bool has(const std::string& name) const { return values_.count(name) || set_.count(name); }
  std::string str(const std::string& name, const std::string& def) const;
  // Parsed numbers within [lo, hi]; on failure sets error() and returns false.
  bool number(const std::string& name, double lo, double hi, double& out);
  bool integer(const std::string& name, long long lo, long long hi, long long& out);

 private:
  std::set<std::string> valued_, flags_;
  std::map<std::string, std::string> values_;
  std::set<std::string> set_;
  std::string error_;
};

}  // namespace canopy::app
