// canopy::stream::ServerConfig — every knob of canopy-server, from defaults, a JSON file
// (--config FILE.json) and command-line flags, in that order of precedence.
//
// USAGE
//   ServerConfig cfg;                                     // defaults
//   std::string err;
//   if (load_config_json(text, cfg, err) != ConfigError::none) die(err);  // file keys
//   ... CLI flags overwrite fields ...
//   if (validate(cfg, err) != ConfigError::none) die(err);
//   protocol::Limits limits = limits_of(cfg);             // what welcome advertises
// JSON keys (all optional; unknown keys are an error): port, host, max_sessions, target_fps,
//   width, height, min_width, min_height, max_width, max_height, min_target_fps,
//   max_target_fps, quality, moving_quality, min_quality, max_quality, allowed_origins
//   (array of strings, exact Origin values; empty = any), token (access token; "" = none),
//   scene, web_root, gl ("auto"|"device"|"surfaceless"), encoder_threads, render_threads,
//   max_camera_rate, still_ms, latch_wait_ms, idle_timeout_s, half_open_s.
// DOES NOT
//   Read files (the caller passes the text), touch sockets or GL. No secret is ever put into an
//   error message.
// THREADING
//   Plain value; functions are pure.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "protocol/protocol.hpp"

namespace canopy::stream {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: the kernel picks a free port (printed on start)
  int max_sessions = 8;
  double target_fps = 30.0;  // default per session
  int width = 800, height = 600;  // default frame size (hello sets its own)
  int min_width = protocol::kMinSize, min_height = protocol::kMinSize;
  int max_width = 1920, max_height = 1200;
  double min_target_fps = 1.0, max_target_fps = 60.0;
  int quality = 80;         // default full (still/refined) JPEG quality
  int moving_quality = 60;  // JPEG quality while the camera moves (never above `quality`)
  int min_quality = 10, max_quality = 95;
  std::vector<std::string> allowed_origins;  // empty: any Origin (or none) accepted
  std::string token;                         // access token; empty: none required
  std::string scene;                         // empty: the built-in default forest
  std::string web_root;                      // empty: <exe>/../../client-web
  std::string gl = "auto";
  int encoder_threads = 2;
  // GL contexts, each on its own render thread with its own engine and impostor cache (of
  // impostors.cache_mb each); sessions are shared out among them. More than one pays for
  // several viewers on a software renderer (docs/results.md, "Capacity"), not for one.
  int render_threads = 1;
  int max_camera_rate = 240;
  double still_ms = 100.0;  // camera quiet this long -> the refined frame
  // Longest wait, just before a moving frame is drawn, for a camera message that is due (never
  // more than half the camera's interval; 0: never wait). See Pacer::latch_wait_until.
  double latch_wait_ms = 8.0;
  // A session from which no protocol message (camera, ack, ping, settings) arrived for this long
  // is closed with 1008 "idle_timeout". Viewers ping every few seconds, so only dead clients go.
  double idle_timeout_s = 120.0;
  // Half-open connections: after `half_open_s / 2` without any data from the peer the server sends
  // a WebSocket PING; a peer that still sends nothing (not even the PONG) by `half_open_s` is
  // dropped without a close handshake (its socket is presumed dead).
  int half_open_s = 40;
};

enum class ConfigError { none, bad_json, unknown_key, bad_type, out_of_range, inconsistent };

const char* to_string(ConfigError e);

// Applies the keys present in `json_text` onto `cfg`.
ConfigError load_config_json(const std::string& json_text, ServerConfig& cfg, std::string& error);
// Checks ranges and consistency (min <= default <= max, ...).
ConfigError validate(const ServerConfig& cfg, std::string& error);
// The limits this server advertises in welcome.
protocol::Limits limits_of(const ServerConfig& cfg);
// "a,b,c" -> {"a","b","c"} (empty items dropped).
std::vector<std::string> split_list(const std::string& text);

}  // namespace canopy::stream
