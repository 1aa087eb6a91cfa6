// canopy::app::Args — strict command-line parsing shared by the executables, and
// keep_large_allocations(), the allocator setting their main() makes first.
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

// Keeps freed large blocks in the process's heap (glibc: mmap and trim thresholds raised to
// 64 and 256 MiB) instead of handing them back to the kernel on every free. A rendered frame
// allocates and frees several MiB (llvmpipe's binning, images), and with glibc's default
// threshold each frame paid page faults for all of it: thesis-23k-160 ran at half its frame
// rate until some large block had raised glibc's dynamic threshold. Call first in main().
void keep_large_allocations();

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
