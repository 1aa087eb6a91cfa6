// canopy-load command line: strict parsing into Options (no exit, no I/O), plus ws:// URLs.
// Every flag is --name VALUE (or --name=VALUE) or a boolean; numbers are parsed whole; unknown
// flags are errors. Values, any thread.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace canopy::load {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // a client saw an error or got no frames
inline constexpr int kExitUsage = 2;
inline constexpr int kExitIo = 3;       // report / plot not writable, keyframe file unreadable
inline constexpr std::size_t kMaxCookieBytes = 1024;  // fits lws's 4 KiB handshake buffer

struct Url {
  std::string host;
  int port = 80;
  std::string path = "/";  // includes any query
};
// ws://HOST[:PORT][/PATH[?QUERY]] only. False on anything else.
bool parse_url(const std::string& text, Url& out);

enum class PathKind { flythrough, orbit, random, file };

struct Options {
  std::string url;
  Url target;
  int clients = 1;
  double duration_s = 10.0;
  PathKind path = PathKind::flythrough;
  std::string path_file;      // PathKind::file
  double fps = 30.0;          // settings.target_fps
  double camera_rate = 0.0;   // camera messages/s; 0: same as fps
  int width = 800;
  int height = 600;
  bool verify = false;
  bool reconnect = false;
  std::vector<int> sweep;     // client counts; empty: one step with `clients`
  std::string token;
  std::string cookie;         // Cookie header sent with every handshake; "": none
  std::string report;         // JSON report path (required)
  std::string plot;           // sweep PNG; "": <report without .json>-capacity.png
  unsigned long long seed = 1;
  bool quiet = false;         // no progress line even on a terminal
  bool help = false;
};

struct ParseResult {
  Options options;
  std::string error;  // "" when ok
  bool ok() const { return error.empty(); }
};

// args excludes argv[0].
ParseResult parse_args(const std::vector<std::string>& args);
std::string help_text();
std::string to_string(PathKind kind);

}  // namespace canopy::load
