#include "stream/server.hpp"

#include <libwebsockets.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <unordered_map>
#include <unordered_set>
#include <variant>

#include "stream/http_util.hpp"
#include "stream/render_loop.hpp"
#include "stream/session.hpp"

namespace canopy::stream {

static_assert(kWirePad >= LWS_PRE, "kWirePad must cover LWS_PRE");

namespace {

namespace proto = canopy::protocol;

std::atomic<bool> g_stop{false};
std::atomic<lws_context*> g_context{nullptr};

constexpr std::int64_t kHelloTimeoutUs = 10'000'000;
constexpr std::int64_t kTickUs = 1'000'000;  // stats + hello timeout check
constexpr std::size_t kMaxTextQueue = 64;   // queued text messages per connection
constexpr std::int64_t kShutdownGraceUs = 3'000'000;

// Constant-time comparison: the token's content never shortens the time taken.
bool same_secret(const std::string& a, const std::string& b) {
  unsigned diff = static_cast<unsigned>(a.size() ^ b.size());
  for (std::size_t i = 0; i < a.size(); ++i) diff |= unsigned(std::uint8_t(a[i]) ^ std::uint8_t(i < b.size() ? b[i] : 0));
  return diff == 0;
}

bool has_token(const std::string& list, std::string_view want) {
  std::size_t i = 0;
  while (i <= list.size()) {
    std::size_t j = std::min(list.find(',', i), list.size());
    std::string_view t(list.data() + i, j - i);
    while (!t.empty() && t.front() == ' ') t.remove_prefix(1);
    while (!t.empty() && t.back() == ' ') t.remove_suffix(1);
    if (t == want) return true;
    i = j + 1;
  }
  return false;
}

std::string header(lws* wsi, lws_token_indexes h) {
  const int n = lws_hdr_total_length(wsi, h);
  if (n <= 0 || n > 8192) return {};
  std::string s(std::size_t(n) + 1, '\0');
  const int got = lws_hdr_copy(wsi, s.data(), n + 1, h);
  if (got < 0) return {};
  s.resize(std::size_t(got));
  return s;
}

// "token" from the URL query (?token=...), or "" when absent.
std::string query_token(lws* wsi) {
  char buf[proto::kMaxTokenBytes + 16];
  for (int i = 0; i < 32; ++i) {
    const int n = lws_hdr_copy_fragment(wsi, buf, int(sizeof buf), WSI_TOKEN_HTTP_URI_ARGS, i);
    if (n < 0) break;
    if (std::strncmp(buf, "token=", 6) == 0) return std::string(buf + 6, std::size_t(n) - 6);
  }
  return {};
}

double p95(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(std::ceil(0.95 * double(v.size())) - 1))];
}

// Per-connection state of a WebSocket. Service thread only.
struct Connection {
  lws* wsi = nullptr;
  std::uint64_t id = 0;
  std::int64_t opened_us = 0;
  std::int64_t last_message_us = 0;  // last complete client message (idle timeout)
  bool admitted = false;      // counted against max_sessions
  bool upgrade_authed = false;  // a valid token came with the upgrade URL
  bool hello = false;
  std::shared_ptr<Session> session;
  std::string rx;
  bool rx_skip = false;       // discarding the rest of an oversized message
  std::deque<std::string> text_out;
  bool closing = false;
  int close_code = 1000;
  std::string close_reason;
  std::uint32_t next_frame_id = 1;
  RateWindow camera_rate{240};
  std::uint64_t cameras_dropped = 0;
  ErrorBudget errors;
  std::int64_t window_start_us = 0;
  std::uint64_t frames_sent = 0, bytes_sent = 0;
};

struct WsPss {
  Connection* conn;
};

}  // namespace

class Server::Impl {
 public:
  Impl(const ServerConfig& cfg, const engine::Forest& forest, const impostor::Config& icfg,
       const ServerPaths& paths)
      : cfg_(cfg),
        forest_(forest),
        paths_(paths),
        limits_(limits_of(cfg)),
        render_(forest, icfg, hub_, metrics_,
                RenderConfig{.platform = platform_of(cfg.gl),
                             .encoder_threads = cfg.encoder_threads,
                             .render_threads = cfg.render_threads}) {
    compute_scene_info();
  }
  ~Impl() {
    if (ctx_) {
      g_context = nullptr;
      lws_context_destroy(ctx_);
    }
    render_.stop();
  }

  bool start(std::string& error);
  int run();
  int port() const { return port_; }
  std::string gl_renderer() const { return render_.gl_renderer(); }
  int on_event(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len);

 private:
  static gl::Platform platform_of(const std::string& name) {
    gl::Platform p = gl::Platform::Auto;
    gl::parse_platform(name, p);
    return p;
  }
  void compute_scene_info();
  // HTTP
  int on_http(lws* wsi, const char* uri);
  int on_confirm_upgrade(lws* wsi);
  // `head_only`: a HEAD request; the headers (Content-Length of `body` included) without the body.
  int respond(lws* wsi, unsigned status, const char* content_type, const std::string& body, bool head_only = false);
  // The status line and security headers, then `body` when given (a HEAD passes nullptr).
  int respond_headers(lws* wsi, unsigned status, const char* content_type, std::size_t length,
                      const char* cache_control, const std::string* body);
  std::string healthz_body(bool& ready) const;
  // WebSocket
  int on_established(lws* wsi, WsPss* pss);
  int on_receive(Connection& c, const void* in, std::size_t len, bool binary, bool final_fragment);
  int on_writeable(Connection& c);
  void on_timer(Connection& c);
  void on_closed(WsPss* pss);
  void on_wake();
  void handle_text(Connection& c, std::string_view text);
  void handle(Connection& c, const proto::Hello& m);
  void handle(Connection& c, const proto::Camera& m);
  void handle(Connection& c, const proto::Settings& m);
  void handle(Connection& c, const proto::Ack& m);
  void handle(Connection& c, const proto::Ping& m);
  void send_text(Connection& c, std::string text);
  // `reply`: send the `error` message (still subject to the reply rate); `counts`: charge the
  // error budget. Fatal codes always reply and close.
  void report_error(Connection& c, proto::ErrorCode code, const std::string& field, const std::string& message,
                    bool reply = true, bool counts = true);
  void close_with(Connection& c, int code, const std::string& reason, const std::string& message);
  std::string stats_json(Connection& c);
  void begin_shutdown();

  ServerConfig cfg_;
  const engine::Forest& forest_;
  ServerPaths paths_;
  proto::Limits limits_;
  Hub hub_;
  ServerMetrics metrics_;
  RenderLoop render_;
  proto::Bounds bounds_;
  proto::CameraPose spawn_;
  lws_context* ctx_ = nullptr;
  lws_protocols protocols_[3]{};
  lws_retry_bo_t retry_{};  // PING after half_open_s / 2 silent, hang up after half_open_s
  int port_ = 0;
  bool stopping_ = false;
  std::int64_t stop_deadline_us_ = 0;
  std::uint64_t next_id_ = 1;
  int admitted_ = 0;
  std::unordered_map<std::uint64_t, Connection*> conns_;
  std::unordered_set<lws*> upgrade_authed_;
};

namespace {
int lws_callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len) {
  auto* impl = static_cast<Server::Impl*>(lws_context_user(lws_get_context(wsi)));
  if (!impl) return lws_callback_http_dummy(wsi, reason, user, in, len);
  try {
    return impl->on_event(wsi, reason, user, in, len);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "canopy-server: internal error (%s); closing that connection\n", e.what());
    return -1;
  }
}
}  // namespace

void Server::Impl::compute_scene_info() {
  const auto& cyl = forest_.cylinders();
  const scene::Area area = forest_.layout().area;
  glm::vec3 lo(area.min.x, 0.0f, area.min.y), hi(area.max.x, 0.0f, area.max.y);
  for (const auto& c : cyl) {
    const scene::Aabb b = scene::aabb_of(c);
    lo = glm::min(lo, b.min);
    hi = glm::max(hi, b.max);
  }
  for (int i = 0; i < 3; ++i) {
    bounds_.min[std::size_t(i)] = std::clamp(double(lo[i]), -proto::kMaxCoord, proto::kMaxCoord);
    bounds_.max[std::size_t(i)] = std::clamp(double(hi[i]), -proto::kMaxCoord, proto::kMaxCoord);
  }
  const scene::Camera s = forest_.layout().spawn();
  spawn_.pos = {double(s.pos.x), double(s.pos.y), double(s.pos.z)};
  spawn_.yaw = proto::normalize_yaw(double(s.yaw));
  spawn_.pitch = std::clamp(double(s.pitch), -proto::kMaxPitch, proto::kMaxPitch);
  spawn_.fov = std::clamp(double(s.fov), proto::kMinFov, proto::kMaxFov);
}

bool Server::Impl::start(std::string& error) {
  if (!render_.start(error)) return false;
  lws_set_log_level(LLL_ERR, nullptr);
  protocols_[0] = {"http", lws_callback, 0, 0, 0, nullptr, 0};
  protocols_[1] = {"canopy.v1", lws_callback, sizeof(WsPss), proto::kMaxTextBytes, 1, nullptr, 0};
  protocols_[2] = {nullptr, nullptr, 0, 0, 0, nullptr, 0};
  lws_context_creation_info info;
  std::memset(&info, 0, sizeof info);
  info.port = cfg_.port;
  info.iface = cfg_.host.c_str();
  info.protocols = protocols_;
  info.user = this;
  // Not LWS_SERVER_OPTION_HTTP_HEADERS_SECURITY_BEST_PRACTICES_ENFORCE: its CSP (no blob:) would be
  // sent next to ours; every response carries our own security headers instead.
  info.options = 0;
  info.max_http_header_data = 8192;  // long URLs get a 414 from on_http, not a dropped socket
  info.timeout_secs = 20;
  retry_.secs_since_valid_ping = std::uint16_t(std::max(1, cfg_.half_open_s / 2));
  retry_.secs_since_valid_hangup = std::uint16_t(cfg_.half_open_s);
  info.retry_and_idle_policy = &retry_;
  ctx_ = lws_create_context(&info);
  if (!ctx_) {
    error = "cannot listen on " + cfg_.host + ":" + std::to_string(cfg_.port) + " (address in use or not local?)";
    render_.stop();
    return false;
  }
  g_context = ctx_;
  lws_vhost* vh = lws_get_vhost_by_name(ctx_, "default");
  port_ = vh ? lws_get_vhost_listen_port(vh) : cfg_.port;
  hub_.set_wake([ctx = ctx_] { lws_cancel_service(ctx); });
  return true;
}

int Server::Impl::run() {
  while (true) {
    if (lws_service(ctx_, 0) < 0) break;
    if (g_stop && !stopping_) begin_shutdown();
    if (stopping_ && (conns_.empty() || now_us() > stop_deadline_us_)) break;
  }
  hub_.set_wake(nullptr);
  render_.stop();
  return 0;
}

void Server::Impl::begin_shutdown() {
  stopping_ = true;
  stop_deadline_us_ = now_us() + kShutdownGraceUs;
  for (auto& [id, c] : conns_) close_with(*c, 1001, "shutdown", "server shutting down");
}

int Server::Impl::on_event(lws* wsi, lws_callback_reasons reason, void* user, void* in, std::size_t len) {
  switch (reason) {
    case LWS_CALLBACK_HTTP:
      return on_http(wsi, static_cast<const char*>(in));
    case LWS_CALLBACK_HTTP_CONFIRM_UPGRADE:
      return on_confirm_upgrade(wsi);
    case LWS_CALLBACK_HTTP_FILE_COMPLETION:
      return lws_http_transaction_completed(wsi) ? -1 : 0;
    case LWS_CALLBACK_ESTABLISHED:
      return on_established(wsi, static_cast<WsPss*>(user));
    case LWS_CALLBACK_RECEIVE: {
      auto* pss = static_cast<WsPss*>(user);
      if (!pss || !pss->conn) return -1;
      return on_receive(*pss->conn, in, len, lws_frame_is_binary(wsi) != 0, lws_is_final_fragment(wsi) != 0);
    }
    case LWS_CALLBACK_SERVER_WRITEABLE: {
      auto* pss = static_cast<WsPss*>(user);
      if (!pss || !pss->conn) return -1;
      return on_writeable(*pss->conn);
    }
    case LWS_CALLBACK_TIMER: {
      auto* pss = static_cast<WsPss*>(user);
      if (pss && pss->conn) on_timer(*pss->conn);
      return 0;
    }
    case LWS_CALLBACK_CLOSED:
      on_closed(static_cast<WsPss*>(user));
      return 0;
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
      on_wake();
      return 0;
    case LWS_CALLBACK_WSI_DESTROY:
      upgrade_authed_.erase(wsi);
      return 0;
    default:
      return lws_callback_http_dummy(wsi, reason, user, in, len);
  }
}

// ---------------------------------------------------------------- HTTP
int Server::Impl::respond(lws* wsi, unsigned status, const char* content_type, const std::string& body,
                          bool head_only) {
  return respond_headers(wsi, status, content_type, body.size(), "no-store", head_only ? nullptr : &body);
}

int Server::Impl::respond_headers(lws* wsi, unsigned status, const char* content_type, std::size_t length,
                                  const char* cache_control, const std::string* body) {
  std::vector<unsigned char> buf(LWS_PRE + 2048 + (body ? body->size() : 0));
  unsigned char* start = buf.data() + LWS_PRE;
  unsigned char* p = start;
  unsigned char* end = buf.data() + buf.size() - 1;
  auto add = [&](const char* name, std::string_view value) {
    return lws_add_http_header_by_name(wsi, reinterpret_cast<const unsigned char*>(name),
                                       reinterpret_cast<const unsigned char*>(value.data()), int(value.size()), &p, end);
  };
  if (lws_add_http_common_headers(wsi, status, content_type, length, &p, end)) return -1;
  for (const HeaderLine& h : kSecurityHeaders)
    if (add(h.name, h.value)) return -1;
  if (add("cache-control:", cache_control) || lws_finalize_http_header(wsi, &p, end)) return -1;
  if (body) {
    std::memcpy(p, body->data(), body->size());
    p += body->size();
  }
  // Headers and body in one write (they fit one buffer); lws buffers what the socket refuses.
  if (lws_write(wsi, start, std::size_t(p - start), LWS_WRITE_HTTP_HEADERS) < 0) return -1;
  return lws_http_transaction_completed(wsi) ? -1 : 0;
}

std::string Server::Impl::healthz_body(bool& ready) const {
  const bool full = admitted_ >= cfg_.max_sessions;
  ready = !stopping_ && !full;
  nlohmann::json j;
  j["status"] = stopping_ ? "stopping" : full ? "full" : "ok";
  j["ready"] = ready;
  j["sessions"] = admitted_;
  j["capacity"] = cfg_.max_sessions;
  j["gl_renderer"] = render_.gl_renderer();
  j["uptime_s"] = double(now_us()) / 1e6;
  j["instances"] = forest_.instances().size();
  return j.dump() + "\n";
}

int Server::Impl::on_http(lws* wsi, const char* uri_c) {
  const std::string uri = uri_c ? uri_c : "";
  // GET and HEAD only (HEAD: the same headers, no body); lws answers malformed requests itself.
  const bool head = lws_hdr_total_length(wsi, WSI_TOKEN_HEAD_URI) > 0;
  if (!head && lws_hdr_total_length(wsi, WSI_TOKEN_GET_URI) <= 0)
    return respond(wsi, 405, "text/plain; charset=utf-8", "method not allowed\n");
  auto reply = [&](unsigned status, const char* type, const std::string& body) {
    return respond(wsi, status, type, body, head);
  };
  if (uri.size() > 1024 || lws_hdr_total_length(wsi, WSI_TOKEN_HTTP_URI_ARGS) > 1024)
    return reply(414, "text/plain; charset=utf-8", "URI too long\n");
  if (uri == "/healthz") {
    bool ready = false;
    const std::string body = healthz_body(ready);
    return reply(ready ? 200 : 503, "application/json", body);
  }
  if (uri == "/metrics")
    return reply(200, "text/plain; version=0.0.4; charset=utf-8", metrics_.prometheus(admitted_, cfg_.max_sessions));
  if (uri == "/ws") return reply(400, "text/plain; charset=utf-8", "WebSocket upgrade (canopy.v1) required\n");

  StaticFile f;
  if (uri == "/protocol/canopy-protocol.mjs") f = resolve_static(paths_.protocol_dir, "/canopy-protocol.mjs");
  else f = resolve_static(paths_.web_root, uri);
  if (f.status == StaticStatus::not_found && (uri == "/" || uri == "/index.html"))
    return reply(200, "text/html; charset=utf-8",
                 "<!doctype html><meta charset=utf-8><title>Canopy</title>"
                 "<p>canopy-server is running. The web viewer (client-web/) is not installed here; "
                 "connect a client to <code>/ws</code> (subprotocol canopy.v1).</p>\n");
  switch (f.status) {
    case StaticStatus::bad_request: return reply(400, "text/plain; charset=utf-8", "bad request\n");
    case StaticStatus::forbidden: return reply(403, "text/plain; charset=utf-8", "forbidden\n");
    case StaticStatus::not_found: return reply(404, "text/plain; charset=utf-8", "not found\n");
    case StaticStatus::ok: break;
  }
  if (head) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(f.path, ec);
    if (ec) return reply(404, "text/plain; charset=utf-8", "not found\n");
    return respond_headers(wsi, 200, f.mime.c_str(), std::size_t(size), "no-cache", nullptr);
  }
  std::string extra;
  for (const HeaderLine& h : kSecurityHeaders) (((extra += h.name) += ' ') += h.value) += "\r\n";
  extra += "cache-control: no-cache\r\n";
  const int n = lws_serve_http_file(wsi, f.path.c_str(), f.mime.c_str(), extra.c_str(), int(extra.size()));
  if (n < 0 || (n > 0 && lws_http_transaction_completed(wsi))) return -1;
  return 0;
}

int Server::Impl::on_confirm_upgrade(lws* wsi) {
  auto reject = [&](unsigned status, const char* why, std::string_view reason) {
    metrics_.session_rejected(reason);
    respond(wsi, status, "text/plain; charset=utf-8", std::string(why) + "\n");
    return 1;
  };
  if (stopping_) return reject(503, "shutting down", "shutdown");
  if (header(wsi, WSI_TOKEN_GET_URI) != "/ws") return reject(404, "no WebSocket here (use /ws)", "path");
  if (!has_token(header(wsi, WSI_TOKEN_PROTOCOL), proto::kSubprotocol))
    return reject(400, "subprotocol canopy.v1 required", "subprotocol");
  if (!cfg_.allowed_origins.empty()) {
    const std::string origin = header(wsi, WSI_TOKEN_ORIGIN);
    if (std::find(cfg_.allowed_origins.begin(), cfg_.allowed_origins.end(), origin) == cfg_.allowed_origins.end())
      return reject(403, "origin not allowed", "unauthorized");
  }
  if (!cfg_.token.empty()) {
    const std::string t = query_token(wsi);
    if (!t.empty() && !same_secret(t, cfg_.token)) return reject(401, "bad access token", "unauthorized");
    if (!t.empty()) upgrade_authed_.insert(wsi);
  }
  return 0;
}

// ---------------------------------------------------------------- WebSocket
int Server::Impl::on_established(lws* wsi, WsPss* pss) {
  if (!pss) return -1;
  auto* c = new Connection;
  c->wsi = wsi;
  c->id = next_id_++;
  c->opened_us = now_us();
  c->last_message_us = c->opened_us;
  c->window_start_us = c->opened_us;
  c->camera_rate = RateWindow(std::uint32_t(cfg_.max_camera_rate));
  c->upgrade_authed = upgrade_authed_.erase(wsi) > 0;
  pss->conn = c;
  conns_[c->id] = c;
  lws_set_timer_usecs(wsi, kTickUs);
  if (stopping_) {
    close_with(*c, 1001, "shutdown", "server shutting down");
  } else if (admitted_ >= cfg_.max_sessions) {
    metrics_.session_rejected("server_full");
    report_error(*c, proto::ErrorCode::server_full, "", "server full (" + std::to_string(cfg_.max_sessions) +
                                                            " sessions); try again later");
  } else {
    c->admitted = true;
    ++admitted_;
    metrics_.session_opened();
  }
  return 0;
}

void Server::Impl::on_closed(WsPss* pss) {
  if (!pss || !pss->conn) return;
  Connection* c = pss->conn;
  pss->conn = nullptr;
  if (c->admitted) --admitted_;
  hub_.remove(c->id);
  conns_.erase(c->id);
  delete c;
}

void Server::Impl::on_wake() {
  if (g_stop && !stopping_) begin_shutdown();
  for (std::uint64_t id : hub_.take_writable()) {
    auto it = conns_.find(id);
    if (it != conns_.end()) lws_callback_on_writable(it->second->wsi);
  }
}

void Server::Impl::send_text(Connection& c, std::string text) {
  if (c.text_out.size() >= kMaxTextQueue) return;  // a client that never reads: drop, never grow
  c.text_out.push_back(std::move(text));
  lws_callback_on_writable(c.wsi);
}

void Server::Impl::close_with(Connection& c, int code, const std::string& reason, const std::string& message) {
  if (c.closing) return;
  proto::Bye bye;
  bye.code = code;
  bye.reason = reason;
  bye.message = message;
  send_text(c, proto::serialize(proto::ServerMessage{bye}));
  c.closing = true;
  c.close_code = code;
  c.close_reason = reason;
  lws_callback_on_writable(c.wsi);
}

void Server::Impl::report_error(Connection& c, proto::ErrorCode code, const std::string& field,
                                const std::string& message, bool reply, bool counts) {
  if (c.closing) return;
  metrics_.protocol_error();
  const proto::ErrorPolicy policy = proto::error_policy(code);
  const std::int64_t now = now_us();
  const bool exhausted = !policy.fatal && counts && c.errors.add(now);
  if (policy.fatal || (reply && c.errors.may_reply(now))) {
    proto::ServerError e;
    e.code = code;
    e.message = message.size() > 1000 ? message.substr(0, 1000) : message;
    e.fatal = policy.fatal;
    e.field = field;
    send_text(c, proto::serialize(proto::ServerMessage{e}));
  }
  if (policy.fatal) close_with(c, int(policy.close), std::string(proto::to_string(code)), message);
  else if (exhausted) close_with(c, int(proto::CloseCode::policy), "error_limit", "too many protocol errors");
}

int Server::Impl::on_receive(Connection& c, const void* in, std::size_t len, bool binary, bool final_fragment) {
  if (c.closing) return 0;  // draining towards the close: ignore input
  if (binary) {
    report_error(c, proto::ErrorCode::binary_not_allowed, "", "binary messages are not allowed from clients");
    return 0;
  }
  if (!c.rx_skip) {
    if (c.rx.size() + len > proto::kMaxTextBytes) {
      c.rx.clear();
      c.rx_skip = true;
      report_error(c, proto::ErrorCode::too_large, "", "text message over 65536 bytes");
    } else {
      c.rx.append(static_cast<const char*>(in), len);
    }
  }
  if (!final_fragment || lws_remaining_packet_payload(c.wsi) > 0) return 0;
  c.last_message_us = now_us();
  if (!c.rx_skip) handle_text(c, c.rx);
  c.rx.clear();
  c.rx_skip = false;
  return 0;
}

void Server::Impl::handle_text(Connection& c, std::string_view text) {
  if (!c.admitted) return;  // server_full: closing
  auto r = proto::parse_client_message(text);
  if (!r.ok()) return report_error(c, r.error().code, r.error().field, r.error().message);
  if (auto seq = proto::check_sequence(c.hello, r.value()))
    return report_error(c, *seq, "", *seq == proto::ErrorCode::hello_required ? "the first message must be hello"
                                                                               : "hello was already received");
  std::visit([&](const auto& m) { handle(c, m); }, r.value());
}

void Server::Impl::handle(Connection& c, const proto::Hello& m) {
  if (m.version != proto::kVersion)
    return report_error(c, proto::ErrorCode::version_unsupported, "version", "only protocol version 1 is supported");
  if (!cfg_.token.empty() && !c.upgrade_authed && !same_secret(m.token, cfg_.token)) {
    metrics_.session_rejected("unauthorized");
    return report_error(c, proto::ErrorCode::unauthorized, "token", "missing or wrong access token");
  }
  if (auto e = proto::check_limits(m, limits_)) return report_error(c, e->code, e->field, e->message);
  c.hello = true;
  const std::int64_t now = now_us();
  PacerConfig pc;
  pc.target_fps = cfg_.target_fps;
  pc.max_in_flight = limits_.max_frames_in_flight;
  pc.still_us = std::int64_t(cfg_.still_ms * 1000.0);
  pc.latch_wait_us = std::int64_t(cfg_.latch_wait_ms * 1000.0);
  auto s = std::make_shared<Session>(c.id, pc);
  s->pose = spawn_;
  s->camera_seq = 0;
  s->camera_recv_us = std::uint64_t(now);
  s->settings.width = m.width;
  s->settings.height = m.height;
  s->settings.target_fps = cfg_.target_fps;
  s->settings.quality = cfg_.quality;
  s->moving_quality = cfg_.moving_quality;
  c.session = s;

  proto::Welcome w;
  w.session = "s" + std::to_string(c.id);
  w.server = "canopy/0.1.0";
  w.server_us = std::uint64_t(now);
  w.scene = bounds_;
  w.instances = std::uint32_t(forest_.instances().size());
  w.spawn = spawn_;
  w.limits = limits_;
  w.settings = s->settings;
  send_text(c, proto::serialize(proto::ServerMessage{w}));
  c.window_start_us = now;
  hub_.add(std::move(s));
}

void Server::Impl::handle(Connection& c, const proto::Camera& m) {
  const std::int64_t now = now_us();
  if (!c.camera_rate.allow(now)) {
    // SPEC.md 3: the first dropped camera and every max_camera_rate-th after it charge the error
    // budget, so a sustained flood closes the session; the reply goes out at most once a second.
    const bool counts = c.cameras_dropped++ % std::uint64_t(cfg_.max_camera_rate) == 0;
    const bool reply = c.camera_rate.report_due(now);
    if (counts || reply)
      report_error(c, proto::ErrorCode::rate_limited, "", "camera messages over max_camera_rate; dropped", reply,
                   counts);
    return;
  }
  {
    std::lock_guard lock(c.session->mu);
    c.session->pose = m.pose;
    c.session->camera_seq = m.seq;
    c.session->camera_recv_us = std::uint64_t(now);
    c.session->camera_t_ms = m.t_ms;
    c.session->pacer.on_camera(now);
  }
  hub_.notify_render();
}

void Server::Impl::handle(Connection& c, const proto::Settings& m) {
  if (auto e = proto::check_limits(m, limits_)) return report_error(c, e->code, e->field, e->message);
  {
    std::lock_guard lock(c.session->mu);
    proto::EffectiveSettings& s = c.session->settings;
    if (m.target_fps) s.target_fps = *m.target_fps, c.session->pacer.set_target_fps(*m.target_fps);
    if (m.mode) s.mode = *m.mode;
    if (m.quality) s.quality = *m.quality;
    if (m.width) s.width = *m.width;
    if (m.height) s.height = *m.height;
    c.session->pacer.on_change();
  }
  hub_.notify_render();
}

void Server::Impl::handle(Connection& c, const proto::Ack& m) {
  {
    std::lock_guard lock(c.session->mu);
    c.session->pacer.on_ack(m.frame);
  }
  hub_.notify_render();
}

void Server::Impl::handle(Connection& c, const proto::Ping& m) {
  proto::Pong p;
  p.id = m.id;
  p.t_ms = m.t_ms;
  p.server_us = std::uint64_t(now_us());
  send_text(c, proto::serialize(proto::ServerMessage{p}));
}

std::string Server::Impl::stats_json(Connection& c) {
  const std::int64_t now = now_us();
  proto::Stats st;
  StatsWindow w;
  {
    std::lock_guard lock(c.session->mu);
    w = std::move(c.session->window);
    c.session->window = {};
    st.width = c.session->settings.width;
    st.height = c.session->settings.height;
    st.mode = c.session->settings.mode;
    st.target_fps = c.session->settings.target_fps;
    st.frames_dropped = c.session->frames_dropped;
    st.impostors_displayed = c.session->impostors_displayed;
    st.scene_quality = std::clamp(c.session->scene_quality, 0.0, 1.0);
    st.failure_rate = std::clamp(c.session->failure_rate, 0.0, 1.0);
  }
  const double secs = std::max(1e-3, double(now - c.window_start_us) / 1e6);
  c.window_start_us = now;
  st.server_us = std::uint64_t(now);
  st.fps = double(w.frames) / secs;
  if (w.frames > 0) {
    st.render_ms = w.render_ms_sum / double(w.frames);
    st.encode_ms = w.encode_ms_sum / double(w.frames);
    st.frame_ms = st.render_ms + st.encode_ms;
  }
  st.latency_ms = p95(std::move(w.latency_ms));
  st.frames_sent = c.frames_sent;
  st.bytes_sent = c.bytes_sent;
  st.impostors_rendered = w.impostors_rendered;
  return proto::serialize(proto::ServerMessage{st});
}

void Server::Impl::on_timer(Connection& c) {
  const std::int64_t now = now_us();
  if (!c.closing && c.admitted && !c.hello && now - c.opened_us >= kHelloTimeoutUs) {
    close_with(c, int(proto::CloseCode::policy), "hello_timeout", "no hello within 10 s");
  } else if (!c.closing && c.hello && double(now - c.last_message_us) >= cfg_.idle_timeout_s * 1e6) {
    metrics_.session_timed_out();
    close_with(c, int(proto::CloseCode::policy), "idle_timeout",
               "no message for " + std::to_string(int(cfg_.idle_timeout_s)) + " s");
  } else if (!c.closing && c.hello && c.session) {
    send_text(c, stats_json(c));
  } else if (c.closing && stopping_) {
    lws_callback_on_writable(c.wsi);
  }
  lws_set_timer_usecs(c.wsi, kTickUs);
}

int Server::Impl::on_writeable(Connection& c) {
  if (!c.text_out.empty()) {
    const std::string t = std::move(c.text_out.front());
    c.text_out.pop_front();
    std::vector<unsigned char> buf(LWS_PRE + t.size());
    std::memcpy(buf.data() + LWS_PRE, t.data(), t.size());
    if (lws_write(c.wsi, buf.data() + LWS_PRE, t.size(), LWS_WRITE_TEXT) < 0) return -1;
    lws_callback_on_writable(c.wsi);  // more text, a frame, or the close may follow
    return 0;
  }
  if (c.closing) {
    const std::string& r = c.close_reason;
    lws_close_reason(c.wsi, static_cast<lws_close_status>(c.close_code),
                     reinterpret_cast<unsigned char*>(const_cast<char*>(r.data())), std::min<std::size_t>(r.size(), 123));
    return -1;
  }
  if (!c.session) return 0;
  std::optional<EncodedFrame> f;
  {
    std::lock_guard lock(c.session->mu);
    if (c.session->outbox) {
      f = std::move(c.session->outbox);
      c.session->outbox.reset();
      c.session->last_sent_render_no = f->render_no;
    }
  }
  if (!f) return 0;
  const std::int64_t now = now_us();
  f->header.frame_id = c.next_frame_id++;
  f->header.send_us = std::uint64_t(now);
  proto::encode_frame_header(f->header, f->bytes.data() + kWirePad);
  const std::size_t n = f->bytes.size() - kWirePad;
  const double latency_ms = double(std::int64_t(f->header.send_us) - std::int64_t(f->header.recv_us)) / 1000.0;
  {
    std::lock_guard lock(c.session->mu);
    c.session->pacer.on_sent(f->header.frame_id, now);
    c.session->window.frames++;
    c.session->window.render_ms_sum += f->render_ms;
    c.session->window.encode_ms_sum += f->encode_ms;
    if (c.session->window.latency_ms.size() < kMaxLatencySamples) c.session->window.latency_ms.push_back(latency_ms);
  }
  c.frames_sent++;
  c.bytes_sent += n;
  metrics_.frame_sent(n, (f->render_ms + f->encode_ms) / 1000.0, f->render_ms / 1000.0, f->encode_ms / 1000.0,
                      latency_ms / 1000.0);
  hub_.notify_render();
  if (lws_write(c.wsi, f->bytes.data() + kWirePad, n, LWS_WRITE_BINARY) < 0) return -1;
  return 0;
}

// ---------------------------------------------------------------- Server
Server::Server(const ServerConfig& cfg, const engine::Forest& forest, const impostor::Config& impostor_cfg,
               const ServerPaths& paths)
    : impl_(std::make_unique<Impl>(cfg, forest, impostor_cfg, paths)) {}
Server::~Server() = default;
bool Server::start(std::string& error) { return impl_->start(error); }
int Server::port() const { return impl_->port(); }
std::string Server::gl_renderer() const { return impl_->gl_renderer(); }
int Server::run() { return impl_->run(); }

void Server::request_stop() {
  g_stop = true;
  if (lws_context* ctx = g_context.load()) lws_cancel_service(ctx);
}

}  // namespace canopy::stream
