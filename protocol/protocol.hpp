// canopy_protocol: Canopy's wire protocol v1 (WebSocket subprotocol "canopy.v1").
//
// PURPOSE
//   One place that knows the wire format, shared by the server, the C++ test/load clients and
//   (as a twin, protocol/canopy-protocol.mjs) the browser. The full contract is protocol/SPEC.md;
//   the shared test vectors in protocol/vectors/ are checked by both implementations.
//
// USAGE
//   Server, one text frame in:
//     auto r = canopy::protocol::parse_client_message(text);
//     if (!r.ok()) send(serialize(ServerError{r.error().code, r.error().message, ...}));
//     else std::visit(handler, r.value());          // Hello | Camera | Settings | Ack | Ping
//   Server, one frame out:
//     uint8_t hdr[kFrameHeaderSize]; encode_frame_header(h, hdr);   // then the JPEG bytes
//     std::string welcome = serialize(Welcome{...});
//   Client: serialize(Camera{...}) / parse_server_message(text) / decode_frame_header(p, n).
//
// WHAT IT DOES NOT DO
//   No sockets, no session state, no rate limiting, no clock: those belong to the server. The
//   helpers check_sequence() and error_policy() only encode the rules SPEC.md states.
//   It does not clamp: an out-of-range value is an error, never silently fixed (yaw is the one
//   normalised field, by definition).
//
// ERRORS AND SAFETY
//   Nothing here throws out of the API or aborts on any input: every parse/decode returns a
//   Result holding either the value or an Error {ErrorCode, field, message}. Inputs are bounded
//   before parsing (size, nesting depth). Designed to be fuzzed (tests/fuzz/).
//
// THREADING
//   Pure functions over their arguments; no globals, no shared state. Any thread may call any
//   function concurrently.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace canopy::protocol {

// ---- constants (SPEC.md "Limits") ----
inline constexpr int kVersion = 1;
inline constexpr std::string_view kSubprotocol = "canopy.v1";
inline constexpr std::size_t kMaxTextBytes = 65536;  // 64 KiB, UTF-8 bytes of one text message
inline constexpr int kMaxDepth = 16;                  // JSON nesting ([ and {)
inline constexpr int kMinSize = 16;                   // width / height in pixels
inline constexpr int kMaxSize = 4096;
inline constexpr double kMinFov = 1.0;  // vertical, degrees
inline constexpr double kMaxFov = 179.0;
inline constexpr double kMaxPitch = 89.9;  // degrees, |pitch| <= this
inline constexpr double kMaxCoord = 1e6;   // metres, |pos[i]| <= this
inline constexpr double kMinTargetFps = 1.0;
inline constexpr double kMaxTargetFps = 240.0;
inline constexpr int kMinQuality = 1;
inline constexpr int kMaxQuality = 100;
inline constexpr std::size_t kMaxTokenBytes = 1024;
inline constexpr std::size_t kMaxShortStringBytes = 256;      // client name, session, reason
inline constexpr double kMaxClientTimeMs = 9007199254740991.0;  // 2^53 - 1
inline constexpr std::uint64_t kMaxJsonInteger = 9007199254740991ULL;  // 2^53 - 1
inline constexpr int kErrorBudget = 10;         // non-fatal errors per window before close 1008
inline constexpr int kErrorWindowSeconds = 10;

// ---- error codes (SPEC.md "Error codes"); wire names are the enumerator names ----
enum class ErrorCode : std::uint8_t {
  bad_json,
  unknown_type,
  missing_field,
  bad_type,
  out_of_range,
  not_finite,
  too_large,
  hello_required,
  duplicate_hello,
  version_unsupported,
  rate_limited,
  server_full,
  unauthorized,
  binary_not_allowed,
  internal,
};
inline constexpr int kErrorCodeCount = 15;

std::string_view to_string(ErrorCode code);
std::optional<ErrorCode> error_code_from_string(std::string_view name);

// WebSocket close codes used by v1 (RFC 6455 section 7.4.1).
enum class CloseCode : std::uint16_t {
  normal = 1000,
  going_away = 1001,
  unsupported_data = 1003,
  policy = 1008,
  too_big = 1009,
  internal_error = 1011,
  try_again_later = 1013,
};

// What the server does after sending an `error` with this code (SPEC.md table).
struct ErrorPolicy {
  bool fatal = false;  // true: close right after the error message
  CloseCode close = CloseCode::policy;  // close code when fatal, or when the error budget runs out
};
ErrorPolicy error_policy(ErrorCode code);

struct Error {
  ErrorCode code = ErrorCode::internal;
  std::string field;    // JSON path of the offending field ("pos[1]", "limits.max_width"), or ""
  std::string message;  // one line, for people; tests assert code and field, not this text
};

// Either a value or an Error. Small on purpose (C++20 has no std::expected).
template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Result(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)
  bool ok() const { return v_.index() == 0; }
  const T& value() const { return std::get<0>(v_); }
  T& value() { return std::get<0>(v_); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

// ---- shared value types ----
enum class Mode : std::uint8_t { impostor, true_geometry };  // wire: "impostor" | "true"
std::string_view to_string(Mode mode);

using Vec3 = std::array<double, 3>;

// Camera convention: metres, Y up; yaw degrees (0 looks toward -Z, +90 toward -X);
// pitch degrees, + looks up; fov = vertical field of view in degrees.
struct CameraPose {
  Vec3 pos{0.0, 0.0, 0.0};
  double yaw = 0.0;
  double pitch = 0.0;
  double fov = 60.0;
};

// Yaw folded into [-180, 180). Finite input gives finite output.
double normalize_yaw(double degrees);

// ---- client -> server ----
struct Hello {
  int version = kVersion;
  int width = 0;
  int height = 0;
  std::string token;   // optional; "" = none
  std::string client;  // optional free-form client name, e.g. "canopy-web/0.1"
};
struct Camera {
  std::uint32_t seq = 0;
  double t_ms = 0.0;  // client clock, milliseconds (optional on the wire, default 0)
  CameraPose pose;    // yaw already normalised after parse
};
struct Settings {  // any subset; an empty settings message is valid and changes nothing
  std::optional<double> target_fps;
  std::optional<Mode> mode;
  std::optional<int> quality;
  std::optional<int> width;
  std::optional<int> height;
};
struct Ack {
  std::uint32_t frame = 0;
};
struct Ping {
  std::optional<std::uint32_t> id;
  std::optional<double> t_ms;
};
using ClientMessage = std::variant<Hello, Camera, Settings, Ack, Ping>;

std::string_view type_name(const ClientMessage& message);  // "hello", "camera", ...

// Strict parse + validation of one text frame. Never throws.
Result<ClientMessage> parse_client_message(std::string_view text);

// JSON text of a client message (for C++ clients and tests). Does not validate.
std::string serialize(const ClientMessage& message);

// Session ordering rule: the first message must be hello, and only the first.
// Returns hello_required / duplicate_hello, or nullopt when the message may be handled.
std::optional<ErrorCode> check_sequence(bool hello_seen, const ClientMessage& message);

// ---- server -> client ----
struct Bounds {
  Vec3 min{0.0, 0.0, 0.0};
  Vec3 max{0.0, 0.0, 0.0};
};
struct Limits {  // what this server accepts; every value within the protocol limits above
  int min_width = kMinSize;
  int min_height = kMinSize;
  int max_width = kMaxSize;
  int max_height = kMaxSize;
  double min_target_fps = kMinTargetFps;
  double max_target_fps = kMaxTargetFps;
  int min_quality = kMinQuality;
  int max_quality = kMaxQuality;
  std::uint32_t max_message_bytes = static_cast<std::uint32_t>(kMaxTextBytes);
  std::uint32_t max_frames_in_flight = 2;
  std::uint32_t max_camera_rate = 240;  // camera messages per second before rate_limited
};
struct EffectiveSettings {
  int width = 800;
  int height = 600;
  double target_fps = 30.0;
  Mode mode = Mode::impostor;
  int quality = 80;
};
struct Welcome {
  int version = kVersion;
  std::string session;
  std::string server;             // e.g. "canopy/0.1.0"
  std::uint64_t server_us = 0;    // now, on the epoch used by every *_us field
  std::string epoch = "server_start";
  Bounds scene;
  std::uint32_t instances = 0;
  CameraPose spawn;
  Limits limits;
  EffectiveSettings settings;
};
struct Stats {  // about once a second; window = since the previous stats
  std::uint64_t server_us = 0;
  double fps = 0.0;          // frames sent per second
  double target_fps = 0.0;
  int width = 0;
  int height = 0;
  Mode mode = Mode::impostor;
  double frame_ms = 0.0;     // mean server time per frame (render + readback + encode)
  double render_ms = 0.0;
  double encode_ms = 0.0;
  double latency_ms = 0.0;   // p95 of camera received -> frame sent, this window
  std::uint64_t frames_sent = 0;   // totals since welcome
  std::uint64_t frames_dropped = 0;
  std::uint64_t bytes_sent = 0;
  std::uint32_t impostors_displayed = 0;  // last frame
  std::uint32_t impostors_rendered = 0;   // re-rendered this window
  double scene_quality = 0.0;   // 0..1
  double failure_rate = 0.0;    // 0..1
};
struct ServerError {
  ErrorCode code = ErrorCode::internal;
  std::string message;
  bool fatal = false;      // a close follows
  std::string field;       // optional, "" = none
  std::string code_name;   // parse only: the wire name as received (unknown names map to internal)
};
struct Pong {
  std::optional<std::uint32_t> id;
  std::optional<double> t_ms;
  std::uint64_t server_us = 0;
};
struct Bye {
  int code = static_cast<int>(CloseCode::normal);  // the close code that follows
  std::string reason;    // short token: "shutdown", "server_full", "idle_timeout", ...
  std::string message;   // optional, for people
};
using ServerMessage = std::variant<Welcome, Stats, ServerError, Pong, Bye>;

std::string_view type_name(const ServerMessage& message);  // "welcome", "stats", ...
std::string serialize(const ServerMessage& message);
// Validating parse of a server text frame (C++ clients, load tool, tests). Never throws.
Result<ServerMessage> parse_server_message(std::string_view text);

// Server-side narrowing: a hello or settings that is valid for the protocol but outside this
// server's limits. Returns out_of_range with the field, or nullopt.
std::optional<Error> check_limits(const Hello& hello, const Limits& limits);
std::optional<Error> check_limits(const Settings& settings, const Limits& limits);

// ---- binary frames (server -> client only) ----
inline constexpr std::array<std::uint8_t, 4> kFrameMagic{'C', 'N', 'P', 'Y'};
inline constexpr std::size_t kFrameHeaderSize = 48;

enum class Codec : std::uint8_t { jpeg = 1 };
inline constexpr std::uint8_t kFlagRefined = 0x01;       // still/refined full-quality frame
inline constexpr std::uint8_t kFlagTrueGeometry = 0x02;  // rendered without impostors

struct FrameHeader {
  std::uint8_t version = kVersion;
  std::uint8_t codec = static_cast<std::uint8_t>(Codec::jpeg);
  std::uint16_t header_length = kFrameHeaderSize;  // decode: as received; encode: always 48
  std::uint32_t frame_id = 0;
  std::uint32_t camera_seq = 0;  // echoed camera seq; 0 = spawn camera (none received yet)
  std::uint16_t width = 0;
  std::uint16_t height = 0;
  std::uint32_t render_us = 0;
  std::uint32_t encode_us = 0;
  std::uint64_t recv_us = 0;  // server time the echoed camera arrived
  std::uint64_t send_us = 0;  // server time the frame was handed to the socket
  std::uint8_t flags = 0;
};

enum class HeaderError : std::uint8_t {
  too_short,          // fewer than 48 bytes
  bad_magic,          // not "CNPY"
  bad_version,        // version != 1
  bad_header_length,  // header_length < 48
  truncated,          // header_length > buffer size
  bad_codec,          // codec not 1 (JPEG)
  bad_size,           // width or height outside 16..4096
};
std::string_view to_string(HeaderError error);

struct DecodedHeader {
  FrameHeader header;
  std::size_t payload_offset = 0;  // = header.header_length; image bytes follow
  std::size_t payload_size = 0;
};
using HeaderResult = std::variant<DecodedHeader, HeaderError>;

// Writes exactly kFrameHeaderSize bytes to out (reserved bytes zero, header_length = 48).
void encode_frame_header(const FrameHeader& header, std::uint8_t* out);
std::array<std::uint8_t, kFrameHeaderSize> encode_frame_header(const FrameHeader& header);
// Never reads outside [data, data + size); data may be null when size is 0.
HeaderResult decode_frame_header(const std::uint8_t* data, std::size_t size);

}  // namespace canopy::protocol
