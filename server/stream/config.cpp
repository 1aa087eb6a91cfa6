#include "stream/config.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

namespace canopy::stream {

namespace {

using nlohmann::json;

ConfigError fail(ConfigError e, std::string& error, std::string msg) {
  error = std::move(msg);
  return e;
}

ConfigError get_int(const json& v, const std::string& key, int& out, std::string& error) {
  if (!v.is_number()) return fail(ConfigError::bad_type, error, "config: '" + key + "' must be an integer");
  const double d = v.get<double>();
  if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 1e9)
    return fail(ConfigError::bad_type, error, "config: '" + key + "' must be an integer");
  out = static_cast<int>(d);
  return ConfigError::none;
}

ConfigError get_num(const json& v, const std::string& key, double& out, std::string& error) {
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    return fail(ConfigError::bad_type, error, "config: '" + key + "' must be a number");
  out = v.get<double>();
  return ConfigError::none;
}

ConfigError get_str(const json& v, const std::string& key, std::string& out, std::string& error) {
  if (!v.is_string()) return fail(ConfigError::bad_type, error, "config: '" + key + "' must be a string");
  out = v.get<std::string>();
  return ConfigError::none;
}

ConfigError apply_key(const std::string& k, const json& v, ServerConfig& c, std::string& e) {
  if (k == "port") return get_int(v, k, c.port, e);
  if (k == "host") return get_str(v, k, c.host, e);
  if (k == "max_sessions") return get_int(v, k, c.max_sessions, e);
  if (k == "target_fps") return get_num(v, k, c.target_fps, e);
  if (k == "width") return get_int(v, k, c.width, e);
  if (k == "height") return get_int(v, k, c.height, e);
  if (k == "min_width") return get_int(v, k, c.min_width, e);
  if (k == "min_height") return get_int(v, k, c.min_height, e);
  if (k == "max_width") return get_int(v, k, c.max_width, e);
  if (k == "max_height") return get_int(v, k, c.max_height, e);
  if (k == "min_target_fps") return get_num(v, k, c.min_target_fps, e);
  if (k == "max_target_fps") return get_num(v, k, c.max_target_fps, e);
  if (k == "quality") return get_int(v, k, c.quality, e);
  if (k == "moving_quality") return get_int(v, k, c.moving_quality, e);
  if (k == "min_quality") return get_int(v, k, c.min_quality, e);
  if (k == "max_quality") return get_int(v, k, c.max_quality, e);
  if (k == "token") return get_str(v, k, c.token, e);
  if (k == "scene") return get_str(v, k, c.scene, e);
  if (k == "web_root") return get_str(v, k, c.web_root, e);
  if (k == "gl") return get_str(v, k, c.gl, e);
  if (k == "encoder_threads") return get_int(v, k, c.encoder_threads, e);
  if (k == "render_threads") return get_int(v, k, c.render_threads, e);
  if (k == "max_camera_rate") return get_int(v, k, c.max_camera_rate, e);
  if (k == "still_ms") return get_num(v, k, c.still_ms, e);
  if (k == "latch_wait_ms") return get_num(v, k, c.latch_wait_ms, e);
  if (k == "idle_timeout_s") return get_num(v, k, c.idle_timeout_s, e);
  if (k == "half_open_s") return get_int(v, k, c.half_open_s, e);
  if (k == "allowed_origins") {
    if (!v.is_array()) return fail(ConfigError::bad_type, e, "config: 'allowed_origins' must be an array of strings");
    c.allowed_origins.clear();
    for (const json& o : v) {
      if (!o.is_string()) return fail(ConfigError::bad_type, e, "config: 'allowed_origins' must be an array of strings");
      c.allowed_origins.push_back(o.get<std::string>());
    }
    return ConfigError::none;
  }
  return fail(ConfigError::unknown_key, e, "config: unknown key '" + k + "'");
}

bool in(int v, int lo, int hi) { return v >= lo && v <= hi; }
bool in(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

}  // namespace

const char* to_string(ConfigError e) {
  switch (e) {
    case ConfigError::none: return "none";
    case ConfigError::bad_json: return "bad_json";
    case ConfigError::unknown_key: return "unknown_key";
    case ConfigError::bad_type: return "bad_type";
    case ConfigError::out_of_range: return "out_of_range";
    case ConfigError::inconsistent: return "inconsistent";
  }
  return "unknown";
}

ConfigError load_config_json(const std::string& json_text, ServerConfig& cfg, std::string& error) {
  const json j = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return fail(ConfigError::bad_json, error, "config: not valid JSON");
  if (!j.is_object()) return fail(ConfigError::bad_json, error, "config: must be a JSON object");
  for (const auto& [key, value] : j.items()) {
    const ConfigError e = apply_key(key, value, cfg, error);
    if (e != ConfigError::none) return e;
  }
  return ConfigError::none;
}

ConfigError validate(const ServerConfig& c, std::string& e) {
  using protocol::kMaxSize;
  using protocol::kMinSize;
  if (!in(c.port, 0, 65535)) return fail(ConfigError::out_of_range, e, "config: port must be 0..65535");
  if (c.host.empty()) return fail(ConfigError::out_of_range, e, "config: host must not be empty");
  if (!in(c.max_sessions, 1, 1024)) return fail(ConfigError::out_of_range, e, "config: max_sessions must be 1..1024");
  if (!in(c.min_width, kMinSize, kMaxSize) || !in(c.max_width, kMinSize, kMaxSize) ||
      !in(c.min_height, kMinSize, kMaxSize) || !in(c.max_height, kMinSize, kMaxSize))
    return fail(ConfigError::out_of_range, e, "config: width/height limits must be 16..4096");
  if (c.min_width > c.max_width || c.min_height > c.max_height)
    return fail(ConfigError::inconsistent, e, "config: min_width/min_height above max_width/max_height");
  if (!in(c.width, c.min_width, c.max_width) || !in(c.height, c.min_height, c.max_height))
    return fail(ConfigError::inconsistent, e, "config: default width/height outside the size limits");
  if (!in(c.min_target_fps, protocol::kMinTargetFps, protocol::kMaxTargetFps) ||
      !in(c.max_target_fps, protocol::kMinTargetFps, protocol::kMaxTargetFps) || c.min_target_fps > c.max_target_fps)
    return fail(ConfigError::out_of_range, e, "config: target fps limits must be 1..240, min <= max");
  if (!in(c.target_fps, c.min_target_fps, c.max_target_fps))
    return fail(ConfigError::inconsistent, e, "config: target_fps outside min/max_target_fps");
  if (!in(c.min_quality, 1, 100) || !in(c.max_quality, 1, 100) || c.min_quality > c.max_quality)
    return fail(ConfigError::out_of_range, e, "config: quality limits must be 1..100, min <= max");
  if (!in(c.quality, c.min_quality, c.max_quality) || !in(c.moving_quality, c.min_quality, c.max_quality))
    return fail(ConfigError::inconsistent, e, "config: quality/moving_quality outside min/max_quality");
  if (c.token.size() > protocol::kMaxTokenBytes)
    return fail(ConfigError::out_of_range, e, "config: token longer than 1024 bytes");
  if (c.gl != "auto" && c.gl != "device" && c.gl != "surfaceless")
    return fail(ConfigError::out_of_range, e, "config: gl must be auto, device or surfaceless");
  if (!in(c.encoder_threads, 1, 16)) return fail(ConfigError::out_of_range, e, "config: encoder_threads must be 1..16");
  if (!in(c.render_threads, 1, 8))
    return fail(ConfigError::out_of_range, e, "config: render_threads must be 1..8");
  if (!in(c.max_camera_rate, 1, 10000)) return fail(ConfigError::out_of_range, e, "config: max_camera_rate must be 1..10000");
  if (!in(c.still_ms, 10.0, 10000.0)) return fail(ConfigError::out_of_range, e, "config: still_ms must be 10..10000");
  if (!in(c.latch_wait_ms, 0.0, 50.0))
    return fail(ConfigError::out_of_range, e, "config: latch_wait_ms must be 0..50");
  if (!in(c.idle_timeout_s, 1.0, 86400.0))
    return fail(ConfigError::out_of_range, e, "config: idle_timeout_s must be 1..86400");
  if (!in(c.half_open_s, 2, 3600)) return fail(ConfigError::out_of_range, e, "config: half_open_s must be 2..3600");
  return ConfigError::none;
}

protocol::Limits limits_of(const ServerConfig& c) {
  protocol::Limits l;
  l.min_width = c.min_width;
  l.min_height = c.min_height;
  l.max_width = c.max_width;
  l.max_height = c.max_height;
  l.min_target_fps = c.min_target_fps;
  l.max_target_fps = c.max_target_fps;
  l.min_quality = c.min_quality;
  l.max_quality = c.max_quality;
  l.max_message_bytes = static_cast<std::uint32_t>(protocol::kMaxTextBytes);
  l.max_frames_in_flight = 2;
  l.max_camera_rate = static_cast<std::uint32_t>(c.max_camera_rate);
  return l;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : text) {
    if (ch == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (ch != ' ') {
      cur += ch;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

}  // namespace canopy::stream
