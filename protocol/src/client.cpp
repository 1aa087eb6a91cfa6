// Client -> server messages: strict parse and plain serialize.
#include "protocol/protocol.hpp"

#include "json_check.hpp"

namespace canopy::protocol {

using detail::find;
using detail::integer_in;
using detail::json;
using detail::need;
using detail::number_in;

namespace {

constexpr std::int64_t kU32Max = 4294967295LL;

int size_field(const json& v, const char* name) {
  return static_cast<int>(integer_in(v, name, kMinSize, kMaxSize));
}

Hello parse_hello(const json& o) {
  Hello h;
  const json& version = need(o, "version", "");
  constexpr auto kBig = static_cast<std::int64_t>(kMaxJsonInteger);
  std::int64_t ver = integer_in(version, "version", -kBig, kBig);
  if (ver != kVersion) {
    detail::fail(ErrorCode::version_unsupported, "version", "only protocol version 1 is supported");
  }
  h.version = kVersion;
  h.width = size_field(need(o, "width", ""), "width");
  h.height = size_field(need(o, "height", ""), "height");
  if (const json* t = find(o, "token")) h.token = detail::string_max(*t, "token", kMaxTokenBytes);
  if (const json* c = find(o, "client")) {
    h.client = detail::string_max(*c, "client", kMaxShortStringBytes);
  }
  return h;
}

Camera parse_camera(const json& o) {
  Camera c;
  c.seq = static_cast<std::uint32_t>(integer_in(need(o, "seq", ""), "seq", 0, kU32Max));
  if (const json* t = find(o, "t")) c.t_ms = number_in(*t, "t", 0.0, kMaxClientTimeMs);
  c.pose.pos = detail::vec3(need(o, "pos", ""), "pos", kMaxCoord);
  c.pose.yaw = normalize_yaw(detail::number(need(o, "yaw", ""), "yaw"));
  c.pose.pitch = number_in(need(o, "pitch", ""), "pitch", -kMaxPitch, kMaxPitch);
  c.pose.fov = number_in(need(o, "fov", ""), "fov", kMinFov, kMaxFov);
  return c;
}

Settings parse_settings(const json& o) {
  Settings s;
  if (const json* v = find(o, "target_fps")) {
    s.target_fps = number_in(*v, "target_fps", kMinTargetFps, kMaxTargetFps);
  }
  if (const json* v = find(o, "mode")) s.mode = detail::mode(*v, "mode");
  if (const json* v = find(o, "quality")) {
    s.quality = static_cast<int>(integer_in(*v, "quality", kMinQuality, kMaxQuality));
  }
  if (const json* v = find(o, "width")) s.width = size_field(*v, "width");
  if (const json* v = find(o, "height")) s.height = size_field(*v, "height");
  return s;
}

Ack parse_ack(const json& o) {
  return Ack{static_cast<std::uint32_t>(integer_in(need(o, "frame", ""), "frame", 0, kU32Max))};
}

Ping parse_ping(const json& o) {
  Ping p;
  if (const json* v = find(o, "id")) {
    p.id = static_cast<std::uint32_t>(integer_in(*v, "id", 0, kU32Max));
  }
  if (const json* v = find(o, "t")) p.t_ms = number_in(*v, "t", 0.0, kMaxClientTimeMs);
  return p;
}

ClientMessage parse_object(const json& o) {
  std::string type = detail::message_type(o);
  if (type == "hello") return parse_hello(o);
  if (type == "camera") return parse_camera(o);
  if (type == "settings") return parse_settings(o);
  if (type == "ack") return parse_ack(o);
  if (type == "ping") return parse_ping(o);
  detail::fail(ErrorCode::unknown_type, "type", "unknown message type");
}

json to_json(const Hello& h) {
  json j = {{"type", "hello"}, {"version", h.version}, {"width", h.width}, {"height", h.height}};
  if (!h.token.empty()) j["token"] = h.token;
  if (!h.client.empty()) j["client"] = h.client;
  return j;
}

json to_json(const Camera& c) {
  return {{"type", "camera"}, {"seq", c.seq},           {"t", c.t_ms},
          {"pos", c.pose.pos}, {"yaw", c.pose.yaw},     {"pitch", c.pose.pitch},
          {"fov", c.pose.fov}};
}

json to_json(const Settings& s) {
  json j = {{"type", "settings"}};
  if (s.target_fps) j["target_fps"] = *s.target_fps;
  if (s.mode) j["mode"] = to_string(*s.mode);
  if (s.quality) j["quality"] = *s.quality;
  if (s.width) j["width"] = *s.width;
  if (s.height) j["height"] = *s.height;
  return j;
}

json to_json(const Ack& a) { return {{"type", "ack"}, {"frame", a.frame}}; }

json to_json(const Ping& p) {
  json j = {{"type", "ping"}};
  if (p.id) j["id"] = *p.id;
  if (p.t_ms) j["t"] = *p.t_ms;
  return j;
}

}  // namespace

std::string_view type_name(const ClientMessage& message) {
  constexpr std::array<std::string_view, 5> names{"hello", "camera", "settings", "ack", "ping"};
  return names[message.index()];
}

Result<ClientMessage> parse_client_message(std::string_view text) {
  return detail::guarded<ClientMessage>(
      [&] { return parse_object(detail::parse_bounded(text)); });
}

std::string serialize(const ClientMessage& message) {
  try {
    return std::visit(
        [](const auto& m) { return to_json(m).dump(-1, ' ', false, json::error_handler_t::replace); },
        message);
  } catch (...) {
    return "{}";  // only on allocation failure or invalid UTF-8 in a string field
  }
}

}  // namespace canopy::protocol
