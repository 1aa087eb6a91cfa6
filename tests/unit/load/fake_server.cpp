#include "fake_server.hpp"

#include <libwebsockets.h>

#include <chrono>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "codec/jpeg.hpp"
#include "protocol/protocol.hpp"

namespace canopy::load::testing {

namespace p = canopy::protocol;

namespace {

double now_ms() {
  using namespace std::chrono;
  return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

struct Conn {
  bool hello = false;
  bool errored = false;
  int width = 0, height = 0;
  double fps = 30.0;
  std::uint32_t seq = 0;
  std::uint32_t frame_id = 0;
  int in_flight = 0;
  int sent = 0;
  double next_frame_ms = 0.0;
  std::vector<std::string> text_out;
  bool close_pending = false;
  int close_code = 1000;
};

}  // namespace

struct FakeServer::Impl {
  FakeServer* owner = nullptr;
  FakeServerConfig config;
  lws_context* context = nullptr;
  std::atomic<bool> stop{false};
  std::map<lws*, Conn> conns;  // service thread only
  std::map<std::pair<int, int>, std::vector<std::uint8_t>> jpegs;
  codec::JpegEncoder encoder;
  double t0 = now_ms();

  const std::vector<std::uint8_t>& jpeg(int w, int h) {
    auto& j = jpegs[{w, h}];
    if (j.empty()) {
      std::vector<std::uint8_t> rgba(static_cast<std::size_t>(w) * h * 4);
      for (std::size_t i = 0; i < rgba.size(); ++i) rgba[i] = static_cast<std::uint8_t>(i * 7);
      encoder.encode(rgba.data(), w, h, 70, false, j);
    }
    return j;
  }

  std::string welcome(const Conn& c) const {
    p::Welcome w;
    w.session = "fake";
    w.server = "fake/0";
    w.server_us = static_cast<std::uint64_t>((now_ms() - t0) * 1000.0);
    w.scene.min = {-90.0, -5.0, -90.0};
    w.scene.max = {90.0, 30.0, 90.0};
    w.instances = 10;
    w.spawn.pos = {0.0, 10.0, 80.0};
    w.settings.width = c.width;
    w.settings.height = c.height;
    w.settings.target_fps = c.fps;
    return p::serialize(p::ServerMessage{w});
  }

  void on_text(lws* wsi, Conn& c, const std::string& text) {
    auto r = p::parse_client_message(text);
    if (!r.ok()) return;
    const p::ClientMessage& m = r.value();
    if (const auto* h = std::get_if<p::Hello>(&m)) {
      c.hello = true;
      c.width = h->width;
      c.height = h->height;
      c.text_out.push_back(welcome(c));
      c.next_frame_ms = now_ms();
      if (config.refuse_all) {
        c.close_pending = true;
        c.close_code = 1013;
        p::Bye bye;
        bye.code = 1013;
        bye.reason = "server_full";
        c.text_out.push_back(p::serialize(p::ServerMessage{bye}));
      }
    } else if (const auto* cam = std::get_if<p::Camera>(&m)) {
      ++owner->cameras_;
      c.seq = cam->seq;
      if (config.error_on_first_camera && !c.errored) {
        c.errored = true;
        p::ServerError e;
        e.code = p::ErrorCode::out_of_range;
        e.message = "test error";
        c.text_out.push_back(p::serialize(p::ServerMessage{e}));
      }
    } else if (const auto* s = std::get_if<p::Settings>(&m)) {
      if (s->target_fps) c.fps = *s->target_fps;
    } else if (std::get_if<p::Ack>(&m)) {
      ++owner->acks_;
      if (c.in_flight > 0) --c.in_flight;
    }
    lws_callback_on_writable(wsi);
  }

  int write(lws* wsi, Conn& c) {
    if (!c.text_out.empty()) {
      std::string t = c.text_out.front();
      c.text_out.erase(c.text_out.begin());
      std::vector<unsigned char> buf(LWS_PRE + t.size());
      std::memcpy(buf.data() + LWS_PRE, t.data(), t.size());
      lws_write(wsi, buf.data() + LWS_PRE, t.size(), LWS_WRITE_TEXT);
      lws_callback_on_writable(wsi);
      return 0;
    }
    if (c.close_pending) {
      lws_close_reason(wsi, static_cast<lws_close_status>(c.close_code), nullptr, 0);
      return -1;
    }
    if (!c.hello || c.in_flight >= 2 || now_ms() < c.next_frame_ms) return 0;
    const auto& j = jpeg(c.width, c.height);
    p::FrameHeader h;
    h.frame_id = ++c.frame_id;
    h.camera_seq = c.seq;
    h.width = static_cast<std::uint16_t>(c.width);
    h.height = static_cast<std::uint16_t>(c.height);
    std::vector<unsigned char> buf(LWS_PRE + p::kFrameHeaderSize + j.size());
    p::encode_frame_header(h, buf.data() + LWS_PRE);
    std::memcpy(buf.data() + LWS_PRE + p::kFrameHeaderSize, j.data(), j.size());
    // Counted before the write: once written, the client may count the frame and the test read
    // frames_sent() before this thread gets on (seen under asan: 180 sent against 181 received).
    ++owner->frames_sent_;
    lws_write(wsi, buf.data() + LWS_PRE, p::kFrameHeaderSize + j.size(), LWS_WRITE_BINARY);
    ++c.in_flight;
    ++c.sent;
    c.next_frame_ms += 1000.0 / c.fps;
    if (config.frames_per_connection > 0 && c.sent >= config.frames_per_connection) {
      c.close_pending = true;
      c.close_code = 1001;
      lws_callback_on_writable(wsi);
    }
    return 0;
  }

  int callback(lws* wsi, lws_callback_reasons reason, void* in, std::size_t len) {
    switch (reason) {
      case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
        std::string cookie;
        const int n = lws_hdr_total_length(wsi, WSI_TOKEN_HTTP_COOKIE);
        if (n > 0) {
          cookie.resize(static_cast<std::size_t>(n) + 1);
          const int got = lws_hdr_copy(wsi, cookie.data(), n + 1, WSI_TOKEN_HTTP_COOKIE);
          cookie.resize(got > 0 ? static_cast<std::size_t>(got) : 0);
        }
        std::lock_guard<std::mutex> lock(owner->cookie_mutex_);
        owner->last_cookie_ = cookie;
        return 0;
      }
      case LWS_CALLBACK_ESTABLISHED:
        conns[wsi] = Conn{};
        ++owner->connections_;
        return 0;
      case LWS_CALLBACK_RECEIVE: {
        auto it = conns.find(wsi);
        if (it != conns.end()) on_text(wsi, it->second, std::string(static_cast<char*>(in), len));
        return 0;
      }
      case LWS_CALLBACK_SERVER_WRITEABLE: {
        auto it = conns.find(wsi);
        return it == conns.end() ? 0 : write(wsi, it->second);
      }
      case LWS_CALLBACK_CLOSED: conns.erase(wsi); return 0;
      default: return 0;
    }
  }

  void run() {
    while (!stop.load()) {
      lws_service(context, 0);
      for (auto& [wsi, c] : conns)
        if (c.hello && now_ms() >= c.next_frame_ms) lws_callback_on_writable(wsi);
    }
  }
};

namespace {

int fake_callback(lws* wsi, lws_callback_reasons reason, void*, void* in, std::size_t len) {
  auto* impl = static_cast<FakeServer::Impl*>(lws_context_user(lws_get_context(wsi)));
  return impl ? impl->callback(wsi, reason, in, len) : 0;
}

const lws_protocols kFakeProtocols[] = {
    {"canopy.v1", fake_callback, 0, 65536, 0, nullptr, 0},
    {nullptr, nullptr, 0, 0, 0, nullptr, 0},
};

// Wakes lws_service() every 2 ms so frames are paced (sul first: its address is the timer's).
struct TickTimer {
  lws_sorted_usec_list_t sul{};
  lws_context* context = nullptr;
};
TickTimer g_tick;  // one fake server at a time per process

void tick(lws_sorted_usec_list_t* sul) {
  auto* t = reinterpret_cast<TickTimer*>(sul);
  lws_sul_schedule(t->context, 0, &t->sul, tick, 2000);
}

}  // namespace

FakeServer::FakeServer(const FakeServerConfig& config) : impl_(std::make_unique<Impl>()) {
  impl_->owner = this;
  impl_->config = config;
  lws_set_log_level(LLL_ERR, nullptr);
  lws_context_creation_info info{};
  info.port = 0;  // ephemeral
  info.iface = "127.0.0.1";
  info.protocols = kFakeProtocols;
  info.user = impl_.get();
  info.gid = -1;
  info.uid = -1;
  impl_->context = lws_create_context(&info);
  if (!impl_->context) return;
  port_ = lws_get_vhost_listen_port(lws_get_vhost_by_name(impl_->context, "default"));
  g_tick.context = impl_->context;
  lws_sul_schedule(impl_->context, 0, &g_tick.sul, tick, 2000);
  thread_ = std::thread([this] { impl_->run(); });
}

FakeServer::~FakeServer() {
  if (!impl_->context) return;
  impl_->stop = true;
  lws_cancel_service(impl_->context);
  if (thread_.joinable()) thread_.join();
  lws_sul_cancel(&g_tick.sul);
  lws_context_destroy(impl_->context);
}

}  // namespace canopy::load::testing
