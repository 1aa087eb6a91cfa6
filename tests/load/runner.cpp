#include "load/runner.hpp"

#include <libwebsockets.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>
#include <deque>
#include <memory>
#include <optional>

#include "codec/jpeg.hpp"
#include "load/script.hpp"
#include "protocol/protocol.hpp"

namespace canopy::load {

namespace {

namespace p = canopy::protocol;

constexpr double kTickMs = 100.0;
constexpr double kCloseGraceMs = 3000.0;
constexpr double kMaxBackoffMs = 5000.0;
constexpr std::size_t kMaxMessageBytes = 64u << 20;  // a frame bigger than this is a bad frame

double now_ms() {
  using namespace std::chrono;
  return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

struct Engine;
struct Session;

// sul first: the scheduler hands back the sul pointer, which is the Timer's address.
struct Timer {
  lws_sorted_usec_list_t sul{};
  Session* owner = nullptr;
};
static_assert(std::is_standard_layout_v<Timer>);

struct EngineTimer {
  lws_sorted_usec_list_t sul{};
  Engine* owner = nullptr;
};
static_assert(std::is_standard_layout_v<EngineTimer>);

Session* owner_of(lws_sorted_usec_list_t* sul) { return reinterpret_cast<Timer*>(sul)->owner; }

struct Session {
  Engine* engine = nullptr;
  ClientStats stats;
  lws* wsi = nullptr;
  bool open = false;
  bool welcomed = false;
  bool closing = false;   // we asked for the close
  bool connecting = false;  // an attempt is under way (CONNECTION_ERROR not yet seen)
  int peer_close = 0;     // close code from the server's close frame
  int bye_code = 0;       // close code announced by `bye` (authoritative: lws 4.1 turns some
                          // registered codes such as 1013 into 1002 on the way)
  Timer camera_timer, retry_timer;
  struct Out {
    std::string text;
    bool ack = false;
  };
  std::deque<Out> outbox;  // hello, settings, acks: in order
  std::optional<std::string> camera;  // newest unsent camera only
  std::uint32_t camera_seq = 0;
  std::string rx;
  bool rx_binary = false;
  std::optional<CameraScript> script;
  int expect_w = 0, expect_h = 0;
  SeqClock clock;
  double next_camera_ms = 0.0;
  double open_since_ms = 0.0;
  int backoff = 0;
  std::unique_ptr<codec::JpegDecoder> decoder;
  std::vector<std::uint8_t> rgba;

  void error(const std::string& kind, const std::string& line) {
    ++stats.errors[kind];
    stats.last_error = line;
  }
};

struct Engine {
  const Options* options = nullptr;
  const std::vector<scene::Keyframe>* keyframes = nullptr;
  lws_context* context = nullptr;
  std::vector<std::unique_ptr<Session>> sessions;
  std::string path;  // with token
  std::string host_header;
  double t0_ms = 0.0;
  bool ending = false;
  double measured_s = 0.0;
  EngineTimer tick;
  double camera_period_ms = 0.0;
};

void connect(Session& s);

void schedule(Engine& e, lws_sorted_usec_list_t& sul, sul_cb_t cb, double delay_ms) {
  lws_sul_schedule(e.context, 0, &sul, cb, static_cast<lws_usec_t>(std::max(0.0, delay_ms) * 1000.0));
}

void retry_cb(lws_sorted_usec_list_t* sul) {
  Session* s = owner_of(sul);
  if (!s->engine->ending) connect(*s);
}

void retry_later(Session& s) {
  const double delay = std::min(kMaxBackoffMs, 250.0 * static_cast<double>(1 << std::min(s.backoff, 5)));
  ++s.backoff;
  schedule(*s.engine, s.retry_timer.sul, retry_cb, delay);
}

void connect_failed(Session& s, const std::string& why) {
  s.connecting = false;
  s.wsi = nullptr;
  ++s.stats.connect_failures;
  if (s.engine->ending) return;
  if (!s.engine->options->reconnect) return s.error("connect_failed", "connect failed: " + why);
  s.stats.last_error = "connect failed: " + why;
  retry_later(s);
}

void lost(Session& s, const std::string& why) {
  const double now = now_ms();
  if (s.open) s.stats.connected_s += (now - s.open_since_ms) / 1000.0;
  s.open = false;
  s.welcomed = false;
  s.wsi = nullptr;
  lws_sul_cancel(&s.camera_timer.sul);
  s.outbox.clear();
  s.camera.reset();
  if (s.engine->ending) return;
  if (!s.engine->options->reconnect) return s.error("dropped", why);
  retry_later(s);
}

void connect(Session& s) {
  Engine& e = *s.engine;
  lws_client_connect_info i{};
  i.context = e.context;
  i.address = e.options->target.host.c_str();
  i.port = e.options->target.port;
  i.path = e.path.c_str();
  i.host = e.host_header.c_str();
  i.origin = e.host_header.c_str();
  i.protocol = p::kSubprotocol.data();
  i.ietf_version_or_minus_one = -1;
  i.opaque_user_data = &s;
  i.pwsi = &s.wsi;
  s.connecting = true;
  // On failure lws normally delivers CONNECTION_ERROR first; count the attempt if it did not.
  if (!lws_client_connect_via_info(&i) && s.connecting) connect_failed(s, "connect refused early");
}

void want_write(Session& s) {
  if (s.wsi) lws_callback_on_writable(s.wsi);
}

void send_control(Session& s, const p::ClientMessage& m) {
  s.outbox.push_back({p::serialize(m), std::holds_alternative<p::Ack>(m)});
  want_write(s);
}

void camera_cb(lws_sorted_usec_list_t* sul) {
  Session& s = *owner_of(sul);
  Engine& e = *s.engine;
  if (!s.welcomed || e.ending) return;
  const double now = now_ms();
  p::Camera c;
  c.seq = ++s.camera_seq;
  c.t_ms = now - e.t0_ms;
  c.pose = s.script->at(c.t_ms / 1000.0);
  s.camera = p::serialize(c);
  want_write(s);
  s.next_camera_ms = std::max(s.next_camera_ms + e.camera_period_ms, now - e.camera_period_ms);
  schedule(e, s.camera_timer.sul, camera_cb, s.next_camera_ms - now);
}

void send_settings(Session& s, const p::Limits& limits);

void on_welcome(Session& s, const p::Welcome& w) {
  Engine& e = *s.engine;
  const Options& o = *e.options;
  if (s.welcomed) return s.error("bad_message", "second welcome");
  s.welcomed = true;
  s.backoff = 0;
  s.stats.session = w.session;
  ++s.stats.connects;
  if (s.stats.connects > 1) ++s.stats.reconnects;
  s.expect_w = w.settings.width;
  s.expect_h = w.settings.height;
  send_settings(s, w.limits);
  if (!s.script) {
    ScriptSpec spec{o.path, e.keyframes, s.stats.seed, s.stats.phase, o.duration_s};
    s.script.emplace(spec, w.scene);
  }
  s.next_camera_ms = now_ms();
  schedule(e, s.camera_timer.sul, camera_cb, 0.0);
}

void on_text(Session& s) {
  const auto r = p::parse_server_message(s.rx);
  if (!r.ok()) return s.error("bad_message", "server message: " + r.error().message);
  const p::ServerMessage& m = r.value();
  if (const auto* w = std::get_if<p::Welcome>(&m)) return on_welcome(s, *w);
  if (const auto* st = std::get_if<p::Stats>(&m)) {
    s.stats.server_fps = st->fps;
    s.stats.server_latency_ms = st->latency_ms;
    s.stats.server_render_ms = st->render_ms;
    s.stats.server_encode_ms = st->encode_ms;
    // The server's effective size after a settings change.
    s.expect_w = st->width;
    s.expect_h = st->height;
    return;
  }
  if (const auto* err = std::get_if<p::ServerError>(&m)) {
    const std::string code = err->code_name.empty() ? std::string(p::to_string(err->code)) : err->code_name;
    return s.error(code, "server error " + code + ": " + err->message);
  }
  if (const auto* bye = std::get_if<p::Bye>(&m)) {
    s.bye_code = bye->code;
    if (!s.engine->ending && !s.engine->options->reconnect)
      s.error("bye_" + bye->reason, "server said bye: " + bye->reason);
  }
}

void verify(Session& s, const p::FrameHeader& h, const std::uint8_t* jpeg, std::size_t n) {
  if (!s.decoder) s.decoder = std::make_unique<codec::JpegDecoder>();
  int w = 0, hh = 0;
  if (!s.decoder->decode({jpeg, n}, w, hh, s.rgba))
    return s.error("verify_decode", "JPEG decode failed: " + s.decoder->error());
  if (w != h.width || hh != h.height)
    return s.error("verify_size", "JPEG is " + std::to_string(w) + "x" + std::to_string(hh) +
                                      ", header says " + std::to_string(h.width) + "x" +
                                      std::to_string(h.height));
  if (s.expect_w && (h.width != s.expect_w || h.height != s.expect_h))
    return s.error("verify_size", "frame is " + std::to_string(w) + "x" + std::to_string(hh) +
                                      ", expected " + std::to_string(s.expect_w) + "x" +
                                      std::to_string(s.expect_h));
  ++s.stats.verified;
}

void on_binary(Session& s) {
  const auto* data = reinterpret_cast<const std::uint8_t*>(s.rx.data());
  const p::HeaderResult r = p::decode_frame_header(data, s.rx.size());
  if (const auto* bad = std::get_if<p::HeaderError>(&r))
    return s.error("bad_frame", "bad frame header: " + std::string(p::to_string(*bad)));
  const p::DecodedHeader& d = std::get<p::DecodedHeader>(r);
  ++s.stats.frames;
  s.stats.bytes += s.rx.size();
  if (d.header.flags & p::kFlagRefined) ++s.stats.refined_frames;
  if (d.header.camera_seq != 0) {
    const double lat = s.clock.take(d.header.camera_seq, now_ms());
    if (lat >= 0.0) s.stats.latency_ms.push_back(lat);
  }
  send_control(s, p::Ack{d.header.frame_id});
  if (s.engine->options->verify) verify(s, d.header, data + d.payload_offset, d.payload_size);
}

void on_receive(Session& s, lws* wsi, const void* in, std::size_t len) {
  if (lws_is_first_fragment(wsi)) {
    s.rx.clear();
    s.rx_binary = lws_frame_is_binary(wsi) != 0;
  }
  if (s.rx.size() + len > kMaxMessageBytes) return s.error("bad_frame", "message over 64 MiB");
  s.rx.append(static_cast<const char*>(in), len);
  if (!lws_is_final_fragment(wsi) || lws_remaining_packet_payload(wsi) != 0) return;
  if (s.rx_binary) on_binary(s);
  else on_text(s);
  s.rx.clear();
}

int write_one(Session& s, lws* wsi) {
  if (s.closing) {
    static const char kReason[] = "done";
    lws_close_reason(wsi, LWS_CLOSE_STATUS_NORMAL,
                     reinterpret_cast<unsigned char*>(const_cast<char*>(kReason)), 4);
    return -1;
  }
  std::string msg;
  bool is_camera = false, is_ack = false;
  if (!s.outbox.empty()) {
    msg = std::move(s.outbox.front().text);
    is_ack = s.outbox.front().ack;
    s.outbox.pop_front();
  } else if (s.camera) {
    msg = std::move(*s.camera);
    s.camera.reset();
    is_camera = true;
  } else {
    return 0;
  }
  std::vector<unsigned char> buf(LWS_PRE + msg.size());
  std::memcpy(buf.data() + LWS_PRE, msg.data(), msg.size());
  if (lws_write(wsi, buf.data() + LWS_PRE, msg.size(), LWS_WRITE_TEXT) < static_cast<int>(msg.size())) {
    s.error("write_failed", "lws_write failed");
    return -1;
  }
  if (is_camera) {
    ++s.stats.cameras_sent;
    s.clock.sent(s.camera_seq, now_ms());
  } else if (is_ack) {
    ++s.stats.acks_sent;
  }
  if (!s.outbox.empty() || s.camera) lws_callback_on_writable(wsi);
  return 0;
}

void on_established(Session& s) {
  const Options& o = *s.engine->options;
  s.open = true;
  s.closing = false;
  s.peer_close = 0;
  s.bye_code = 0;
  s.open_since_ms = now_ms();
  if (s.engine->ending) {  // connected after the step ended: just close
    s.closing = true;
    return want_write(s);
  }
  p::Hello h;
  h.width = o.width;
  h.height = o.height;
  h.token = o.token;
  h.client = "canopy-load/0.1";
  send_control(s, h);
}

// Settings go out after welcome, narrowed into the server's limits like a real client does.
void send_settings(Session& s, const p::Limits& limits) {
  const Options& o = *s.engine->options;
  p::Settings st;
  st.target_fps = std::clamp(o.fps, limits.min_target_fps, std::max(limits.min_target_fps, limits.max_target_fps));
  st.width = std::clamp(o.width, limits.min_width, std::max(limits.min_width, limits.max_width));
  st.height = std::clamp(o.height, limits.min_height, std::max(limits.min_height, limits.max_height));
  s.stats.target_fps = *st.target_fps;
  send_control(s, st);
}

// --cookie: one Cookie header in the upgrade request (a route cookie keeps a client on one
// load-balanced replica, as a browser's does). -1 (fail the connect) if it does not fit.
int append_cookie(Session& s, lws* wsi, void* in, std::size_t len) {
  const std::string& cookie = s.engine->options->cookie;
  if (cookie.empty()) return 0;
  auto** p = static_cast<unsigned char**>(in);
  unsigned char* end = *p + len;
  return lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_COOKIE,
                                      reinterpret_cast<const unsigned char*>(cookie.data()),
                                      static_cast<int>(cookie.size()), p, end)
             ? -1
             : 0;
}

int callback(lws* wsi, lws_callback_reasons reason, void*, void* in, std::size_t len) {
  auto* s = static_cast<Session*>(lws_get_opaque_user_data(wsi));
  if (!s) return 0;
  switch (reason) {
    case LWS_CALLBACK_CLIENT_CONNECTION_ERROR:
      connect_failed(*s, in ? std::string(static_cast<const char*>(in), strnlen(static_cast<const char*>(in), len ? len : 256)) : "unknown");
      return 0;
    case LWS_CALLBACK_CLIENT_ESTABLISHED:
      s->connecting = false;
      on_established(*s);
      return 0;
    case LWS_CALLBACK_CLIENT_APPEND_HANDSHAKE_HEADER:
      return append_cookie(*s, wsi, in, len);
    case LWS_CALLBACK_CLIENT_RECEIVE: on_receive(*s, wsi, in, len); return 0;
    case LWS_CALLBACK_CLIENT_WRITEABLE: return write_one(*s, wsi);
    case LWS_CALLBACK_WS_PEER_INITIATED_CLOSE:
      if (len >= 2) {
        const auto* b = static_cast<const unsigned char*>(in);
        s->peer_close = (b[0] << 8) | b[1];
      }
      return 0;
    case LWS_CALLBACK_CLIENT_CLOSED: {
      const int code = s->bye_code     ? s->bye_code
                       : s->peer_close ? s->peer_close
                       : s->closing    ? 1000
                                       : 1006;
      if (!s->closing || s->peer_close || s->bye_code) s->stats.close_codes.push_back(code);
      lost(*s, "connection closed, code " + std::to_string(code));
      return 0;
    }
    default: return 0;
  }
}

const lws_protocols kProtocols[] = {
    {"canopy.v1", callback, 0, 65536, 0, nullptr, 0},
    {nullptr, nullptr, 0, 0, 0, nullptr, 0},
};

Progress progress_of(const Engine& e, double now) {
  Progress pr;
  pr.elapsed_s = (now - e.t0_ms) / 1000.0;
  pr.duration_s = e.options->duration_s;
  pr.clients = static_cast<int>(e.sessions.size());
  for (const auto& s : e.sessions) {
    pr.connected += s->open ? 1 : 0;
    pr.frames += s->stats.frames;
    pr.errors += s->stats.error_count();
  }
  return pr;
}

// Keeps lws_service() returning at least every 100 ms.
void tick_cb(lws_sorted_usec_list_t* sul) {
  Engine& e = *reinterpret_cast<EngineTimer*>(sul)->owner;
  schedule(e, e.tick.sul, tick_cb, kTickMs);
}

void begin_close(Engine& e, double now) {
  e.ending = true;
  e.measured_s = (now - e.t0_ms) / 1000.0;
  for (auto& s : e.sessions) {
    lws_sul_cancel(&s->camera_timer.sul);
    lws_sul_cancel(&s->retry_timer.sul);
    if (s->wsi) {
      s->closing = true;
      lws_callback_on_writable(s->wsi);
    }
  }
}

bool all_closed(const Engine& e) {
  return std::none_of(e.sessions.begin(), e.sessions.end(),
                      [](const auto& s) { return s->wsi != nullptr || s->connecting; });
}

void make_sessions(Engine& e, int clients) {
  for (int i = 0; i < clients; ++i) {
    auto s = std::make_unique<Session>();
    s->engine = &e;
    s->stats.id = i;
    s->stats.seed = e.options->seed + static_cast<std::uint64_t>(i);
    s->stats.phase = static_cast<double>(i) / clients;
    s->camera_timer.owner = s.get();
    s->retry_timer.owner = s.get();
    e.sessions.push_back(std::move(s));
  }
}

lws_context* make_context(int clients) {
  lws_context_creation_info info{};
  info.port = CONTEXT_PORT_NO_LISTEN;
  info.protocols = kProtocols;
  info.fd_limit_per_thread = static_cast<unsigned int>(3 * clients + 16);
  info.gid = -1;
  info.uid = -1;
  return lws_create_context(&info);
}

void run_loop(Engine& e, const ProgressFn& progress) {
  const double end = e.t0_ms + e.options->duration_s * 1000.0;
  double next_progress = e.t0_ms + 500.0, close_deadline = 0.0;
  while (true) {
    lws_service(e.context, 0);
    const double now = now_ms();
    if (progress && now >= next_progress) {
      progress(progress_of(e, now));
      next_progress = now + 500.0;
    }
    if (!e.ending && now >= end) {
      begin_close(e, now);
      close_deadline = now + kCloseGraceMs;
    }
    if (e.ending && (all_closed(e) || now >= close_deadline)) break;
  }
}

std::string percent_encode(const std::string& s) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

}  // namespace

int ClientStats::error_count() const {
  int n = 0;
  for (const auto& [kind, count] : errors) n += count;
  return n;
}

std::string path_with_token(const std::string& path, const std::string& token) {
  if (token.empty()) return path;
  const char sep = path.find('?') == std::string::npos ? '?' : '&';
  return path + sep + "token=" + percent_encode(token);
}

StepResult run_step(const Options& options, int clients,
                    const std::vector<scene::Keyframe>* keyframes, const ProgressFn& progress) {
  lws_set_log_level(LLL_ERR, nullptr);
  Engine e;
  e.options = &options;
  e.keyframes = keyframes;
  e.path = path_with_token(options.target.path, options.token);
  e.host_header = options.target.host + ":" + std::to_string(options.target.port);
  const double rate = options.camera_rate > 0.0 ? options.camera_rate : options.fps;
  e.camera_period_ms = 1000.0 / rate;
  StepResult result;
  result.clients = clients;
  make_sessions(e, clients);
  e.context = make_context(clients);
  if (!e.context) {
    for (auto& s : e.sessions) s->error("internal", "lws_create_context failed");
  } else {
    e.tick.owner = &e;
    schedule(e, e.tick.sul, tick_cb, 0.0);
    e.t0_ms = now_ms();
    const app::HostSample host_before = app::sample_host();
    for (auto& s : e.sessions) connect(*s);
    run_loop(e, progress);
    result.host = app::host_load(host_before, app::sample_host());
    lws_context_destroy(e.context);
  }
  result.duration_s = e.measured_s > 0.0 ? e.measured_s : options.duration_s;
  for (auto& s : e.sessions) result.per_client.push_back(std::move(s->stats));
  return result;
}

Totals totals(const StepResult& step) {
  Totals t;
  std::vector<double> all;
  for (const ClientStats& c : step.per_client) {
    t.frames += c.frames;
    t.bytes += c.bytes;
    t.cameras += c.cameras_sent;
    t.errors += c.error_count();
    t.reconnects += c.reconnects;
    t.clients_with_frames += c.frames > 0 ? 1 : 0;
    t.clients_with_errors += c.error_count() > 0 ? 1 : 0;
    all.insert(all.end(), c.latency_ms.begin(), c.latency_ms.end());
  }
  const double d = std::max(step.duration_s, 1e-9);
  t.fps = static_cast<double>(t.frames) / d;
  t.bytes_per_s = static_cast<double>(t.bytes) / d;
  t.latency = summarize(std::move(all));
  return t;
}

bool step_failed(const StepResult& step) {
  return std::any_of(step.per_client.begin(), step.per_client.end(), [](const ClientStats& c) {
    return c.frames == 0 || c.error_count() > 0;
  });
}

}  // namespace canopy::load
