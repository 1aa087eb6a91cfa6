// Server -> client messages: serialize, and a validating parse for C++ clients and tests.
#include "protocol/protocol.hpp"

#include "json_check.hpp"

namespace canopy::protocol {

using detail::find;
using detail::integer_in;
using detail::join;
using detail::json;
using detail::need;
using detail::number_in;

namespace {

constexpr std::int64_t kU32Max = 4294967295LL;
constexpr auto kBig = static_cast<std::int64_t>(kMaxJsonInteger);
constexpr double kHuge = 1e300;  // "any finite" for server-reported doubles

// ---- serialize ----
json pose_json(const CameraPose& p) {
  return {{"pos", p.pos}, {"yaw", p.yaw}, {"pitch", p.pitch}, {"fov", p.fov}};
}

json limits_json(const Limits& l) {
  return {{"min_width", l.min_width},
          {"min_height", l.min_height},
          {"max_width", l.max_width},
          {"max_height", l.max_height},
          {"min_target_fps", l.min_target_fps},
          {"max_target_fps", l.max_target_fps},
          {"min_quality", l.min_quality},
          {"max_quality", l.max_quality},
          {"max_message_bytes", l.max_message_bytes},
          {"max_frames_in_flight", l.max_frames_in_flight},
          {"max_camera_rate", l.max_camera_rate}};
}

json settings_json(const EffectiveSettings& s) {
  return {{"width", s.width},
          {"height", s.height},
          {"target_fps", s.target_fps},
          {"mode", to_string(s.mode)},
          {"quality", s.quality}};
}

json to_json(const Welcome& w) {
  return {{"type", "welcome"},
          {"version", w.version},
          {"session", w.session},
          {"server", w.server},
          {"server_us", w.server_us},
          {"epoch", w.epoch},
          {"scene", {{"bounds", {{"min", w.scene.min}, {"max", w.scene.max}}},
                     {"instances", w.instances}}},
          {"spawn", pose_json(w.spawn)},
          {"limits", limits_json(w.limits)},
          {"settings", settings_json(w.settings)}};
}

json to_json(const Stats& s) {
  return {{"type", "stats"},
          {"server_us", s.server_us},
          {"fps", s.fps},
          {"target_fps", s.target_fps},
          {"width", s.width},
          {"height", s.height},
          {"mode", to_string(s.mode)},
          {"frame_ms", s.frame_ms},
          {"render_ms", s.render_ms},
          {"encode_ms", s.encode_ms},
          {"latency_ms", s.latency_ms},
          {"frames_sent", s.frames_sent},
          {"frames_dropped", s.frames_dropped},
          {"bytes_sent", s.bytes_sent},
          {"impostors_displayed", s.impostors_displayed},
          {"impostors_rendered", s.impostors_rendered},
          {"scene_quality", s.scene_quality},
          {"failure_rate", s.failure_rate}};
}

json to_json(const ServerError& e) {
  json j = {{"type", "error"}, {"code", to_string(e.code)}, {"message", e.message},
            {"fatal", e.fatal}};
  if (!e.field.empty()) j["field"] = e.field;
  return j;
}

json to_json(const Pong& p) {
  json j = {{"type", "pong"}, {"server_us", p.server_us}};
  if (p.id) j["id"] = *p.id;
  if (p.t_ms) j["t"] = *p.t_ms;
  return j;
}

json to_json(const Bye& b) {
  return {{"type", "bye"}, {"code", b.code}, {"reason", b.reason}, {"message", b.message}};
}

// ---- parse ----
std::uint64_t u53(const json& o, std::string_view key, std::string_view parent) {
  return static_cast<std::uint64_t>(integer_in(need(o, key, parent), join(parent, key), 0, kBig));
}

int int_in(const json& o, std::string_view key, std::string_view parent, int lo, int hi) {
  return static_cast<int>(integer_in(need(o, key, parent), join(parent, key), lo, hi));
}

double num(const json& o, std::string_view key, std::string_view parent, double lo, double hi) {
  return number_in(need(o, key, parent), join(parent, key), lo, hi);
}

const json& sub(const json& o, std::string_view key, std::string_view parent) {
  return detail::object(need(o, key, parent), join(parent, key));
}

CameraPose parse_pose(const json& o, const std::string& path) {
  CameraPose p;
  p.pos = detail::vec3(need(o, "pos", path), join(path, "pos"), kMaxCoord);
  p.yaw = normalize_yaw(num(o, "yaw", path, -kHuge, kHuge));
  p.pitch = num(o, "pitch", path, -kMaxPitch, kMaxPitch);
  p.fov = num(o, "fov", path, kMinFov, kMaxFov);
  return p;
}

Limits parse_limits(const json& o) {
  const std::string p = "limits";
  Limits l;
  l.min_width = int_in(o, "min_width", p, kMinSize, kMaxSize);
  l.min_height = int_in(o, "min_height", p, kMinSize, kMaxSize);
  l.max_width = int_in(o, "max_width", p, l.min_width, kMaxSize);
  l.max_height = int_in(o, "max_height", p, l.min_height, kMaxSize);
  l.min_target_fps = num(o, "min_target_fps", p, kMinTargetFps, kMaxTargetFps);
  l.max_target_fps = num(o, "max_target_fps", p, l.min_target_fps, kMaxTargetFps);
  l.min_quality = int_in(o, "min_quality", p, kMinQuality, kMaxQuality);
  l.max_quality = int_in(o, "max_quality", p, l.min_quality, kMaxQuality);
  l.max_message_bytes = static_cast<std::uint32_t>(
      int_in(o, "max_message_bytes", p, 1024, static_cast<int>(kMaxTextBytes)));
  l.max_frames_in_flight = static_cast<std::uint32_t>(int_in(o, "max_frames_in_flight", p, 1, 64));
  l.max_camera_rate = static_cast<std::uint32_t>(int_in(o, "max_camera_rate", p, 1, 10000));
  return l;
}

EffectiveSettings parse_effective(const json& o) {
  const std::string p = "settings";
  EffectiveSettings s;
  s.width = int_in(o, "width", p, kMinSize, kMaxSize);
  s.height = int_in(o, "height", p, kMinSize, kMaxSize);
  s.target_fps = num(o, "target_fps", p, kMinTargetFps, kMaxTargetFps);
  s.mode = detail::mode(need(o, "mode", p), "settings.mode");
  s.quality = int_in(o, "quality", p, kMinQuality, kMaxQuality);
  return s;
}

Welcome parse_welcome(const json& o) {
  Welcome w;
  std::int64_t version = integer_in(need(o, "version", ""), "version", -kBig, kBig);
  if (version != kVersion) {
    detail::fail(ErrorCode::version_unsupported, "version", "only protocol version 1 is supported");
  }
  w.session = detail::string_max(need(o, "session", ""), "session", kMaxShortStringBytes);
  w.server = detail::string_max(need(o, "server", ""), "server", kMaxShortStringBytes);
  w.server_us = u53(o, "server_us", "");
  w.epoch = detail::string_max(need(o, "epoch", ""), "epoch", kMaxShortStringBytes);
  const json& scene = sub(o, "scene", "");
  const json& bounds = sub(scene, "bounds", "scene");
  w.scene.min = detail::vec3(need(bounds, "min", "scene.bounds"), "scene.bounds.min", kMaxCoord);
  w.scene.max = detail::vec3(need(bounds, "max", "scene.bounds"), "scene.bounds.max", kMaxCoord);
  w.instances = static_cast<std::uint32_t>(
      integer_in(need(scene, "instances", "scene"), "scene.instances", 0, kU32Max));
  w.spawn = parse_pose(sub(o, "spawn", ""), "spawn");
  w.limits = parse_limits(sub(o, "limits", ""));
  w.settings = parse_effective(sub(o, "settings", ""));
  return w;
}

// Optional stats number: absent = 0.
double opt_num(const json& o, std::string_view key, double lo, double hi) {
  const json* v = find(o, key);
  return v ? number_in(*v, std::string(key), lo, hi) : 0.0;
}

std::uint64_t opt_u53(const json& o, std::string_view key) {
  const json* v = find(o, key);
  return v ? static_cast<std::uint64_t>(integer_in(*v, std::string(key), 0, kBig)) : 0;
}

Stats parse_stats(const json& o) {
  Stats s;
  s.server_us = u53(o, "server_us", "");
  s.fps = num(o, "fps", "", 0.0, kHuge);
  s.width = int_in(o, "width", "", kMinSize, kMaxSize);
  s.height = int_in(o, "height", "", kMinSize, kMaxSize);
  s.mode = detail::mode(need(o, "mode", ""), "mode");
  s.target_fps = opt_num(o, "target_fps", 0.0, kMaxTargetFps);
  s.frame_ms = opt_num(o, "frame_ms", 0.0, kHuge);
  s.render_ms = opt_num(o, "render_ms", 0.0, kHuge);
  s.encode_ms = opt_num(o, "encode_ms", 0.0, kHuge);
  s.latency_ms = opt_num(o, "latency_ms", 0.0, kHuge);
  s.frames_sent = opt_u53(o, "frames_sent");
  s.frames_dropped = opt_u53(o, "frames_dropped");
  s.bytes_sent = opt_u53(o, "bytes_sent");
  s.impostors_displayed = static_cast<std::uint32_t>(std::min<std::uint64_t>(opt_u53(o, "impostors_displayed"), kU32Max));
  s.impostors_rendered = static_cast<std::uint32_t>(std::min<std::uint64_t>(opt_u53(o, "impostors_rendered"), kU32Max));
  s.scene_quality = opt_num(o, "scene_quality", 0.0, 1.0);
  s.failure_rate = opt_num(o, "failure_rate", 0.0, 1.0);
  return s;
}

ServerError parse_error(const json& o) {
  ServerError e;
  e.code_name = detail::string_max(need(o, "code", ""), "code", kMaxShortStringBytes);
  e.code = error_code_from_string(e.code_name).value_or(ErrorCode::internal);
  e.message = detail::string_max(need(o, "message", ""), "message", kMaxTokenBytes);
  if (const json* f = find(o, "fatal")) e.fatal = detail::boolean(*f, "fatal");
  if (const json* f = find(o, "field")) e.field = detail::string_max(*f, "field", kMaxShortStringBytes);
  return e;
}

Pong parse_pong(const json& o) {
  Pong p;
  p.server_us = u53(o, "server_us", "");
  if (const json* v = find(o, "id")) p.id = static_cast<std::uint32_t>(integer_in(*v, "id", 0, kU32Max));
  if (const json* v = find(o, "t")) p.t_ms = number_in(*v, "t", 0.0, kMaxClientTimeMs);
  return p;
}

Bye parse_bye(const json& o) {
  Bye b;
  b.code = int_in(o, "code", "", 1000, 4999);
  b.reason = detail::string_max(need(o, "reason", ""), "reason", kMaxShortStringBytes);
  if (const json* m = find(o, "message")) b.message = detail::string_max(*m, "message", kMaxTokenBytes);
  return b;
}

ServerMessage parse_object(const json& o) {
  std::string type = detail::message_type(o);
  if (type == "welcome") return parse_welcome(o);
  if (type == "stats") return parse_stats(o);
  if (type == "error") return parse_error(o);
  if (type == "pong") return parse_pong(o);
  if (type == "bye") return parse_bye(o);
  detail::fail(ErrorCode::unknown_type, "type", "unknown message type");
}

}  // namespace

std::string_view type_name(const ServerMessage& message) {
  constexpr std::array<std::string_view, 5> names{"welcome", "stats", "error", "pong", "bye"};
  return names[message.index()];
}

std::string serialize(const ServerMessage& message) {
  try {
    return std::visit(
        [](const auto& m) {
          return to_json(m).dump(-1, ' ', false, json::error_handler_t::replace);
        },
        message);
  } catch (...) {
    return R"({"type":"error","code":"internal","message":"serialize failed","fatal":true})";
  }
}

Result<ServerMessage> parse_server_message(std::string_view text) {
  return detail::guarded<ServerMessage>(
      [&] { return parse_object(detail::parse_bounded(text)); });
}

}  // namespace canopy::protocol
