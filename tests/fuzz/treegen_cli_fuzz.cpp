// libFuzzer: the canopy-treegen command-line parser. The input is split at NUL and newline
// bytes into argv[1..] (at most 32 arguments); parse() either returns options or throws the
// CLI's usage failure. It never generates a tree (that takes milliseconds to seconds).
// cli.cpp is included (its parser lives in an anonymous namespace); CANOPY_TREEGEN_CLI_NO_MAIN
// leaves out its main().
#define CANOPY_TREEGEN_CLI_NO_MAIN 1
#include "treegen/cli.cpp"

#include <cstddef>
#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args{"canopy-treegen"};
  std::string cur;
  for (std::size_t i = 0; i < size && args.size() <= 32; ++i) {
    const char c = static_cast<char>(data[i]);
    if (c == '\0' || c == '\n') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (args.size() <= 32 && !cur.empty()) args.push_back(cur);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  try {
    const Options o = parse(static_cast<int>(args.size()), argv.data());
    if (!o.help && (o.species.empty() || !(o.detail >= 0.0 && o.detail <= 1.0))) __builtin_trap();
  } catch (const Failure& f) {
    if (f.code != Exit::Usage) __builtin_trap();  // parsing only ever fails as a usage error
  }
  (void)&run;  // main's body is not fuzzed (it generates trees)
  return 0;
}
