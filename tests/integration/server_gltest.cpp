// canopy-server end to end: HTTP endpoints, the WebSocket session flow, frames, settings, two
// clients, bad input, admission and access control, shutdown. One small scene, 320x240 frames.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "codec/jpeg.hpp"
#include "itest_session.hpp"
#include "protocol/protocol.hpp"
#include "ws_client.hpp"

namespace {

using namespace canopy;
using itest::WsClient;
using itest::WsMessage;
namespace proto = canopy::protocol;

using itest::Clock;
using itest::Frame;
using itest::Session;
using itest::camera;
using itest::temp_dir;
using itest::tiny_scene;
using itest::write_file;

class ServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = new itest::ServerProcess;
    ASSERT_TRUE(server_->start({"--scene", tiny_scene(), "--max-sessions", "4", "--target-fps", "30"}));
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(server_->stop(SIGTERM), 0);
    delete server_;
    server_ = nullptr;
  }
  static int port() { return server_->port(); }
  static itest::ServerProcess* server_;
};
itest::ServerProcess* ServerTest::server_ = nullptr;

TEST_F(ServerTest, HealthzAndMetricsRespond) {
  auto h = itest::http_request(port(), "GET", "/healthz");
  ASSERT_EQ(h.status, 200) << h.head;
  EXPECT_TRUE(h.has_header("content-type: application/json"));
  EXPECT_TRUE(h.has_header("x-content-type-options: nosniff"));
  auto j = nlohmann::json::parse(h.body);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["ready"], true);
  EXPECT_EQ(j["capacity"], 4);
  EXPECT_FALSE(j["gl_renderer"].get<std::string>().empty());

  auto m = itest::http_request(port(), "GET", "/metrics");
  ASSERT_EQ(m.status, 200);
  EXPECT_TRUE(m.has_header("content-type: text/plain"));
  for (const char* name :
       {"canopy_sessions ", "canopy_frames_sent_total ", "canopy_frames_dropped_total ",
        "canopy_frame_seconds_bucket", "canopy_render_seconds_count", "canopy_encode_seconds_sum",
        "canopy_bytes_sent_total ", "canopy_impostor_cache_bytes ",
        "canopy_impostor_cache_entries ", "canopy_impostor_texture_bytes ",
        "canopy_impostor_budget_bytes ", "canopy_frames_floor_bound_total ",
        "canopy_frames_leading_total ", "canopy_render_scene_quality_count ",
        "canopy_impostors_shown_total ", "canopy_impostor_failures_total ",
        "canopy_impostor_pops_total "})
    EXPECT_NE(m.body.find(name), std::string::npos) << name;
}

TEST_F(ServerTest, StaticFilesAndRefusals) {
  auto root = itest::http_request(port(), "GET", "/");
  EXPECT_EQ(root.status, 200);
  EXPECT_TRUE(root.has_header("content-type: text/html"));
  EXPECT_TRUE(root.has_header("content-security-policy: "));
  EXPECT_TRUE(root.has_header("x-content-type-options: nosniff"));
  auto mjs = itest::http_request(port(), "GET", "/protocol/canopy-protocol.mjs");
  EXPECT_EQ(mjs.status, 200);
  EXPECT_TRUE(mjs.has_header("content-type: text/javascript"));
  EXPECT_NE(mjs.body.find("export"), std::string::npos);
  for (const char* bad : {"/../CMakeLists.txt", "/%2e%2e/CMakeLists.txt", "/..%2fCMakeLists.txt",
                          "/%2e%2e%2f%2e%2e%2fetc%2fpasswd", "/.git/config", "/a/../../CMakeLists.txt"}) {
    auto r = itest::http_request(port(), "GET", bad);
    EXPECT_TRUE(r.status == 400 || r.status == 403 || r.status == 404) << bad << " -> " << r.status;
    EXPECT_EQ(r.body.find("cmake_minimum_required"), std::string::npos) << bad;
  }
  EXPECT_EQ(itest::http_request(port(), "GET", "/no-such-file.js").status, 404);
  EXPECT_EQ(itest::http_request(port(), "POST", "/healthz").status, 405);
  const auto longurl = itest::http_request(port(), "GET", "/" + std::string(5000, 'a'));
  EXPECT_NE(longurl.status, 200);
  EXPECT_EQ(itest::http_request(port(), "GET", "/healthz").status, 200);  // still serving
}

TEST_F(ServerTest, UpgradeNeedsSubprotocolAndPath) {
  WsClient a;
  EXPECT_EQ(a.connect(port(), "/ws", ""), 400);
  WsClient b;
  EXPECT_EQ(b.connect(port(), "/elsewhere"), 404);
  WsClient c;
  EXPECT_EQ(c.connect(port(), "/ws", "canopy.v2"), 400);
}

TEST_F(ServerTest, HelloWelcomeFramesEchoSeq) {
  Session s;
  auto w = s.hello(port());
  ASSERT_TRUE(w);
  EXPECT_EQ(w->version, 1);
  EXPECT_EQ(w->settings.width, 320);
  EXPECT_EQ(w->settings.height, 240);
  EXPECT_EQ(w->instances, 16u);
  EXPECT_EQ(w->limits.max_frames_in_flight, 2u);
  auto first = s.any_frame();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->h.camera_seq, 0u);  // spawn camera
  EXPECT_EQ(first->h.frame_id, 1u);
  EXPECT_EQ(first->jpeg_w, 320);
  EXPECT_EQ(first->jpeg_h, 240);
  EXPECT_EQ(first->h.width, 320);
  EXPECT_GE(first->h.send_us, first->h.recv_us);
  {  // upright: the sky (light blue) is mostly in the upper half, the ground in the lower one
    codec::JpegDecoder dec;
    int fw = 0, fh = 0;
    std::vector<std::uint8_t> rgba;
    ASSERT_TRUE(dec.decode(first->jpeg, fw, fh, rgba)) << dec.error();
    const auto blue = [&](int y0, int y1) {
      double sum = 0;
      for (int y = y0; y < y1; ++y)
        for (int x = 0; x < fw; ++x) sum += rgba[(std::size_t(y) * fw + x) * 4 + 2];
      return sum / (double(y1 - y0) * fw);
    };
    EXPECT_GT(blue(0, fh / 2), blue(fh / 2, fh) + 20.0) << "the frame is upside down";
  }

  ASSERT_TRUE(s.send(camera(1, 25)));
  auto f1 = s.frame_where([](const Frame& f) { return f.h.camera_seq == 1; });
  ASSERT_TRUE(f1);
  EXPECT_GT(f1->h.frame_id, first->h.frame_id);
  EXPECT_EQ(f1->jpeg_w, 320);
  ASSERT_TRUE(s.send(camera(7, 20, 30)));
  auto f7 = s.frame_where([](const Frame& f) { return f.h.camera_seq == 7; });
  ASSERT_TRUE(f7);
  EXPECT_GT(f7->h.recv_us, f1->h.recv_us);
  // The camera stopped: a refined (still, full-quality) frame for the last camera follows.
  // (f7 itself may already be it when the moving frame was replaced by the newer still one.)
  if (!(f7->h.flags & proto::kFlagRefined)) {
    auto still = s.frame_where([](const Frame& f) { return (f.h.flags & proto::kFlagRefined) && f.h.camera_seq == 7; }, 10000);
    ASSERT_TRUE(still);
    EXPECT_GT(still->h.frame_id, f7->h.frame_id);
  }
}

TEST_F(ServerTest, SettingsChangeFrameSizeAndPing) {
  Session s;
  ASSERT_TRUE(s.hello(port()));
  ASSERT_TRUE(s.any_frame());
  proto::Settings st;
  st.width = 160;
  st.height = 96;
  st.quality = 50;
  ASSERT_TRUE(s.send(st));
  auto f = s.frame_where([](const Frame& fr) { return fr.h.width == 160; });
  ASSERT_TRUE(f);
  EXPECT_EQ(f->h.height, 96);
  EXPECT_EQ(f->jpeg_w, 160);
  EXPECT_EQ(f->jpeg_h, 96);

  proto::Ping p;
  p.id = 42;
  p.t_ms = 1234.5;
  ASSERT_TRUE(s.send(p));
  auto pong = s.text_of<proto::Pong>();
  ASSERT_TRUE(pong);
  EXPECT_EQ(pong->id, 42u);
  EXPECT_DOUBLE_EQ(*pong->t_ms, 1234.5);

  // A stats message sent before the settings took effect may already be queued: wait for one
  // that reports the new size (stats come about once a second).
  auto stats = s.text_of<proto::Stats>(5000, [](const proto::Stats& x) { return x.width == 160; });
  ASSERT_TRUE(stats) << "no stats with the new width within 5 s";
  EXPECT_EQ(stats->height, 96);
  EXPECT_GE(stats->frames_sent, 1u);
}

TEST_F(ServerTest, TwoClientsAndBadMessages) {
  Session a, b;
  ASSERT_TRUE(a.hello(port()));
  ASSERT_TRUE(b.hello(port(), 128, 128));
  ASSERT_TRUE(a.any_frame());
  ASSERT_TRUE(b.any_frame());

  struct Case {
    std::string raw;
    proto::ErrorCode code;
    std::string field;
  };
  const std::vector<Case> cases = {
      {"{", proto::ErrorCode::bad_json, ""},
      {R"({"type":"dance"})", proto::ErrorCode::unknown_type, ""},
      {R"({"type":"camera","seq":1,"pos":[0,1,2],"yaw":0,"pitch":100,"fov":60})", proto::ErrorCode::out_of_range, "pitch"},
      {R"({"type":"camera","seq":1,"pos":[0,1e309,2],"yaw":0,"pitch":0,"fov":60})", proto::ErrorCode::not_finite, ""},
      {R"({"type":"settings","width":100000})", proto::ErrorCode::out_of_range, "width"},
      {R"({"type":"settings","width":4000})", proto::ErrorCode::out_of_range, "width"},  // over this server's limit
      {R"({"type":"hello","version":1,"width":320,"height":240})", proto::ErrorCode::duplicate_hello, ""},
  };
  for (const Case& c : cases) {
    ASSERT_TRUE(b.ws.send_text(c.raw));
    auto e = b.text_of<proto::ServerError>();
    ASSERT_TRUE(e) << c.raw;
    EXPECT_EQ(e->code, c.code) << c.raw;
    if (!c.field.empty()) {
      EXPECT_EQ(e->field, c.field) << c.raw;
    }
    EXPECT_FALSE(e->fatal);
  }
  // A keeps getting frames for its own camera while B misbehaves.
  ASSERT_TRUE(a.send(camera(3, 22)));
  ASSERT_TRUE(a.frame_where([](const Frame& f) { return f.h.camera_seq == 3 && f.jpeg_w == 320; }));
  // B is still served too.
  ASSERT_TRUE(b.send(camera(5, 18)));
  ASSERT_TRUE(b.frame_where([](const Frame& f) { return f.h.camera_seq == 5 && f.jpeg_w == 128; }));
  // A binary message is fatal: error, then close 1003.
  ASSERT_TRUE(b.ws.send_binary("\x01\x02"));
  auto e = b.text_of<proto::ServerError>();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code, proto::ErrorCode::binary_not_allowed);
  EXPECT_TRUE(e->fatal);
  EXPECT_EQ(b.wait_close(), 1003);
  ASSERT_TRUE(a.send(camera(4, 21)));
  ASSERT_TRUE(a.frame_where([](const Frame& f) { return f.h.camera_seq == 4; }));
}

TEST_F(ServerTest, MessagesBeforeHelloAndErrorBudget) {
  Session s;
  ASSERT_EQ(s.ws.connect(port()), 101);
  ASSERT_TRUE(s.send(camera(1, 20)));
  auto e = s.text_of<proto::ServerError>();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code, proto::ErrorCode::hello_required);
  // Flood of bad messages: the budget (10 per 10 s) closes the session with 1008.
  for (int i = 0; i < 15; ++i) s.ws.send_text("nope");
  EXPECT_EQ(s.wait_close(), 1008);
  auto bye = s.text_of<proto::Bye>(1000);
  ASSERT_TRUE(bye);
  EXPECT_EQ(bye->reason, "error_limit");
  EXPECT_EQ(itest::http_request(port(), "GET", "/healthz").status, 200);
}

TEST_F(ServerTest, OversizedMessageClosesWith1009) {
  Session s;
  ASSERT_TRUE(s.hello(port()));
  ASSERT_TRUE(s.ws.send_text(std::string(70000, ' ')));
  auto e = s.text_of<proto::ServerError>();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code, proto::ErrorCode::too_large);
  EXPECT_EQ(s.wait_close(), 1009);
}

TEST_F(ServerTest, SlowClientDoesNotStallOthers) {
  Session slow, fast;
  ASSERT_TRUE(slow.hello(port()));
  ASSERT_TRUE(fast.hello(port()));
  // `slow` never reads nor acks again; `fast` keeps moving its camera and must keep getting frames.
  int got = 0;
  for (std::uint32_t seq = 1; seq <= 6; ++seq) {
    ASSERT_TRUE(fast.send(camera(seq, 30 - double(seq))));
    if (fast.frame_where([&](const Frame& f) { return f.h.camera_seq == seq; })) ++got;
  }
  EXPECT_EQ(got, 6);
  auto m = itest::http_request(port(), "GET", "/metrics");
  EXPECT_EQ(m.status, 200);
}

// A viewer moving at 2 m/s, sampling its camera 45 times a second, on its own server at 30 FPS
// for 3 s. Each camera is sent up to `jitter_ms` after it was sampled (seeded, uniform: what a
// network adds), with the sample's time as `t` if `send_t`. Returns, from /metrics, frames led,
// impostored frames rendered, impostors shown and failures among them. `scene`: tiny_scene().
struct Lead {
  double leading = 0, frames = 0, shown = 0, failures = 0;
};
Lead lead_share(bool send_t, int jitter_ms, const std::string& scene = tiny_scene()) {
  itest::ServerProcess srv;
  Session s;
  if (!srv.start({"--scene", scene, "--target-fps", "30"}) || !s.hello(srv.port()) ||
      !s.any_frame()) {
    ADD_FAILURE() << "no server, session or first frame";
    return {};
  }
  const auto m0 = itest::http_request(srv.port(), "GET", "/metrics");
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> delay_us(0, jitter_ms * 1000);
  const auto t0 = Clock::now();
  const auto period = std::chrono::microseconds(22222);
  std::uint32_t seq = 0;
  auto sampled = t0;
  auto due = sampled + std::chrono::microseconds(delay_us(rng));
  while (sampled - t0 < std::chrono::seconds(3)) {
    if (Clock::now() >= due) {
      const double t_s = std::chrono::duration<double>(sampled - t0).count();
      proto::Camera c = camera(++seq, 30.0 - 2.0 * t_s);
      if (send_t) c.t_ms = 1000.0 + 1000.0 * t_s;
      EXPECT_TRUE(s.send(c));
      sampled += period;
      due = sampled + std::chrono::microseconds(delay_us(rng));
    }
    const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(due - Clock::now());
    s.frame_where([](const Frame&) { return false; }, int(std::max<std::int64_t>(1, wait.count())));
  }
  const auto m1 = itest::http_request(srv.port(), "GET", "/metrics");
  EXPECT_EQ(m1.status, 200);
  EXPECT_GT(seq, 100u);
  const auto delta = [&](const char* name) {
    return itest::metric_value(m1.body, name) - itest::metric_value(m0.body, name);
  };
  return {delta("canopy_frames_leading_total"), delta("canopy_render_scene_quality_count"),
          delta("canopy_impostors_shown_total"), delta("canopy_impostor_failures_total")};
}

TEST(ServerLead, SteadyCamerasLeadTheBakes) {
  // One camera arrives between some frames, two between others. The planner takes the lead's
  // velocity between the cameras' samples (here their arrivals: no `t`), so the motion is
  // steady in most impostored frames; between the frames' own times it would seem to change
  // speed by half from one frame to the next, and fail the 25 % test in most of them.
  const auto lead = lead_share(false, 0);
  EXPECT_GT(lead.frames, 10.0) << "impostored frames rendered in 3 s";
  EXPECT_GE(lead.leading, 0.6 * lead.frames) << lead.leading << " of " << lead.frames << " led";
}

TEST(ServerLead, TheClientsTimeOutlastsNetworkJitter) {
  // Sent up to 12 ms late (more than a third of a frame), the cameras' arrivals misstate their
  // spacing; their `t` does not, and the server takes that when it is given.
  // (Taken at their arrivals, 53-61 of 92 frames led here; at `t`, 89-90.)
  const auto lead = lead_share(true, 12);
  EXPECT_GT(lead.frames, 10.0) << "impostored frames rendered in 3 s";
  EXPECT_GE(lead.leading, 0.85 * lead.frames) << lead.leading << " of " << lead.frames << " led";
}

TEST(ServerMetricsStreamed, ImpostorsShownAndNoFailures) {
  // The tiny forest with every tree that is not critical drawn as an impostor (the whole view
  // never drawn true because it fits, no spare time to true trees: on a fast host the 16 trees
  // would often be drawn true, and nothing counted). /metrics counts the impostors of every
  // impostored frame, and the planner never shows one past the failure angle two frames
  // running (impostors.failure_frames), so there are no failures.
  const std::string scene = write_file("tiny-impostors.json", R"({"seed": 3,
    "terrain": {"size": [40, 40], "relief": 2, "seed": 5, "draw": true},
    "species": [{"name": "oak", "preset": "broadleaf", "seed": 7, "count": 10, "detail": 0.3},
                {"name": "fir", "preset": "conifer", "seed": 9, "count": 6, "detail": 0.3}],
    "impostors": {"cache_mb": 8, "all_true_fraction": -1, "spare_true_fraction": -1},
    "camera": {"spawn": {"pos": [0, 6, 30], "yaw": 0, "pitch": -5, "fov": 60}}})");
  const auto m = lead_share(true, 0, scene);
  EXPECT_GT(m.frames, 10.0) << "impostored frames rendered in 3 s";
  EXPECT_GT(m.shown, m.frames) << "impostors shown: more than one a frame";
  EXPECT_EQ(m.failures, 0.0);
}

// Two render threads: the sessions are shared out between them (each thread draws its own, with
// its own GL context and engine), every session keeps its frames while another joins and
// leaves, and each thread's cache keeps the scene's budget (tiny_scene: cache_mb 8 each).
TEST(ServerRenderThreads, TwoThreadsShareTheSessionsAndTheBudget) {
  itest::ServerProcess srv;
  ASSERT_TRUE(srv.start({"--scene", tiny_scene(), "--max-sessions", "4", "--render-threads", "2"}));
  Session a, b;
  ASSERT_TRUE(a.hello(srv.port()));
  ASSERT_TRUE(b.hello(srv.port(), 160, 120));
  ASSERT_TRUE(a.send(camera(1, 24)));
  ASSERT_TRUE(b.send(camera(1, 20, 30)));
  ASSERT_TRUE(a.frame_where([](const Frame& f) { return f.h.camera_seq == 1 && f.jpeg_w == 320; }));
  ASSERT_TRUE(b.frame_where([](const Frame& f) { return f.h.camera_seq == 1 && f.jpeg_w == 160; }));
  {
    Session c;
    ASSERT_TRUE(c.hello(srv.port(), 128, 128));
    ASSERT_TRUE(c.any_frame());
    c.ws.close_socket();  // leaves without a close handshake
  }
  for (std::uint32_t seq = 2; seq <= 4; ++seq) {
    ASSERT_TRUE(a.send(camera(seq, 24 - double(seq))));
    ASSERT_TRUE(b.send(camera(seq, 20 - double(seq), 30)));
    ASSERT_TRUE(a.frame_where([&](const Frame& f) { return f.h.camera_seq == seq; })) << seq;
    ASSERT_TRUE(b.frame_where([&](const Frame& f) { return f.h.camera_seq == seq; })) << seq;
  }
  // Each thread reports its cache once a second: wait for both in the sums.
  double t0 = 0, t1 = 0, budget = 0, texture = 0;
  for (int i = 0; i < 50; ++i) {
    const auto m = itest::http_request(srv.port(), "GET", "/metrics");
    ASSERT_EQ(m.status, 200);
    t0 = itest::metric_value(m.body, "canopy_render_thread_frames_total{thread=\"0\"}");
    t1 = itest::metric_value(m.body, "canopy_render_thread_frames_total{thread=\"1\"}");
    budget = itest::metric_value(m.body, "canopy_impostor_budget_bytes");
    texture = itest::metric_value(m.body, "canopy_impostor_texture_bytes");
    if (budget >= 16.0 * 1024 * 1024) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_GT(t0, 0.0) << "thread 0 drew frames";
  EXPECT_GT(t1, 0.0) << "thread 1 drew frames";
  EXPECT_EQ(budget, 16.0 * 1024 * 1024) << "8 MiB a thread";
  EXPECT_GT(texture, 0.0);
  EXPECT_LE(texture, budget);
  EXPECT_EQ(srv.stop(SIGTERM), 0);
}

// When viewers leave so that one render thread has two sessions and the other none, one of the
// two moves over: the idle thread draws frames again, and both sessions keep theirs.
TEST(ServerRenderThreads, ASessionMovesToAThreadLeftIdle) {
  itest::ServerProcess srv;
  ASSERT_TRUE(srv.start({"--scene", tiny_scene(), "--max-sessions", "4", "--render-threads", "2"}));
  const auto thread_frames = [&](int t) {
    const auto m = itest::http_request(srv.port(), "GET", "/metrics");
    return itest::metric_value(
        m.body, "canopy_render_thread_frames_total{thread=\"" + std::to_string(t) + "\"}");
  };
  // Given in turn to the thread with fewest sessions: a and c to thread 0, b and d to thread 1.
  Session a, b, c, d;
  ASSERT_TRUE(a.hello(srv.port(), 128, 96));
  ASSERT_TRUE(a.any_frame());
  ASSERT_TRUE(b.hello(srv.port(), 128, 96));
  ASSERT_TRUE(b.any_frame());
  ASSERT_TRUE(c.hello(srv.port(), 128, 96));
  ASSERT_TRUE(c.any_frame());
  ASSERT_TRUE(d.hello(srv.port(), 128, 96));
  ASSERT_TRUE(d.any_frame());
  b.ws.close_socket();
  d.ws.close_socket();
  // Let the server see them go and the last frames settle, then stream with a and c only.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const double before = thread_frames(1);
  for (std::uint32_t seq = 1; seq <= 10; ++seq) {
    ASSERT_TRUE(a.send(camera(seq, 26 - double(seq) * 0.5)));
    ASSERT_TRUE(c.send(camera(seq, 24 - double(seq) * 0.5, 20)));
    ASSERT_TRUE(a.frame_where([&](const Frame& f) { return f.h.camera_seq == seq; })) << seq;
    ASSERT_TRUE(c.frame_where([&](const Frame& f) { return f.h.camera_seq == seq; })) << seq;
  }
  const double after = thread_frames(1);
  EXPECT_GE(after - before, 5.0) << "thread 1 drew " << after - before
                                 << " frames after b and d left";
  EXPECT_EQ(srv.stop(SIGTERM), 0);
}

// ---- separate servers for admission and access control ----
TEST(ServerAdmission, FullServerClosesWith1013AndHealthzNotReady) {
  itest::ServerProcess srv;
  ASSERT_TRUE(srv.start({"--scene", tiny_scene(), "--max-sessions", "1"}));
  Session a;
  ASSERT_TRUE(a.hello(srv.port()));
  auto h = itest::http_request(srv.port(), "GET", "/healthz");
  EXPECT_EQ(h.status, 503);
  EXPECT_EQ(nlohmann::json::parse(h.body)["ready"], false);
  Session b;
  ASSERT_EQ(b.ws.connect(srv.port()), 101);
  auto e = b.text_of<proto::ServerError>();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code, proto::ErrorCode::server_full);
  EXPECT_EQ(b.wait_close(), 1013);
  ASSERT_TRUE(a.send(camera(2, 20)));
  EXPECT_TRUE(a.frame_where([](const Frame& f) { return f.h.camera_seq == 2; }));  // unaffected
}

TEST(ServerAdmission, SigtermSendsByeAndExitsZero) {
  itest::ServerProcess srv;
  ASSERT_TRUE(srv.start({"--scene", tiny_scene()}));
  Session a;
  ASSERT_TRUE(a.hello(srv.port()));
  ASSERT_TRUE(a.any_frame());
  int rc = -2;
  std::thread t([&] { rc = srv.stop(SIGTERM); });
  auto bye = a.text_of<proto::Bye>(8000);
  const auto code = a.wait_close(8000);
  t.join();
  ASSERT_TRUE(bye);
  EXPECT_EQ(bye->code, 1001);
  EXPECT_EQ(bye->reason, "shutdown");
  EXPECT_EQ(code, 1001);
  EXPECT_EQ(rc, 0);
}

TEST(ServerAccess, TokenAndOrigin) {
  const std::string token_file = write_file("token.txt", "s3cret-token\n");
  itest::ServerProcess srv;
  srv.log_path = temp_dir() + "/token-server.log";
  std::filesystem::remove(srv.log_path);
  ASSERT_TRUE(srv.start({"--scene", tiny_scene(), "--token-file", token_file, "--allowed-origins",
                         "http://good.example,http://127.0.0.1"}));
  WsClient evil;
  EXPECT_EQ(evil.connect(srv.port(), "/ws", "canopy.v1", "http://evil.example"), 403);
  WsClient wrong;
  EXPECT_EQ(wrong.connect(srv.port(), "/ws?token=nope", "canopy.v1", "http://good.example"), 401);
  {
    Session s;  // no token anywhere: unauthorized at hello, close 1008
    ASSERT_EQ(s.ws.connect(srv.port(), "/ws", "canopy.v1", "http://good.example"), 101);
    s.send(proto::Hello{1, 320, 240, "", "t"});
    auto e = s.text_of<proto::ServerError>();
    ASSERT_TRUE(e);
    EXPECT_EQ(e->code, proto::ErrorCode::unauthorized);
    EXPECT_EQ(s.wait_close(), 1008);
  }
  {
    Session s;  // token in hello
    ASSERT_EQ(s.ws.connect(srv.port(), "/ws", "canopy.v1", "http://good.example"), 101);
    s.send(proto::Hello{1, 320, 240, "s3cret-token", "t"});
    ASSERT_TRUE(s.text_of<proto::Welcome>(20000));
    EXPECT_TRUE(s.any_frame());
  }
  {
    Session s;  // token in the URL
    ASSERT_EQ(s.ws.connect(srv.port(), "/ws?token=s3cret-token", "canopy.v1", "http://127.0.0.1"), 101);
    s.send(proto::Hello{1, 320, 240, "", "t"});
    ASSERT_TRUE(s.text_of<proto::Welcome>(20000));
  }
  {
    Session s;  // a wrong token in hello, close to the real one
    ASSERT_EQ(s.ws.connect(srv.port(), "/ws", "canopy.v1", "http://good.example"), 101);
    s.send(proto::Hello{1, 320, 240, "s3cret-tokeN", "t"});
    EXPECT_EQ(s.wait_close(), 1008);
  }
  EXPECT_EQ(srv.stop(SIGTERM), 0);
  // No secret in the logs: neither the real token nor what clients sent.
  std::ifstream logf(srv.log_path);
  std::stringstream log;
  log << logf.rdbuf();
  EXPECT_FALSE(log.str().empty()) << "the server logged nothing at all (is stderr captured?)";
  EXPECT_EQ(log.str().find("s3cret"), std::string::npos) << log.str();
  EXPECT_EQ(log.str().find("nope"), std::string::npos) << log.str();
}

TEST(ServerCli, BadFlagsExitTwoWithOneLine) {
  std::string err;
  EXPECT_EQ(itest::run_server_to_exit({"--bogus"}, &err), 2);
  EXPECT_NE(err.find("canopy-server:"), std::string::npos);
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_EQ(itest::run_server_to_exit({"--port", "70000"}, &err), 2);
  EXPECT_EQ(itest::run_server_to_exit({"--render-threads", "0"}, &err), 2);
  EXPECT_NE(err.find("render-threads"), std::string::npos) << err;
  EXPECT_EQ(itest::run_server_to_exit({"--quality", "80", "--max-quality", "50"}, &err), 2);
  const std::string bad_cfg = write_file("bad-config.json", R"({"port": 1, "colour": "red"})");
  EXPECT_EQ(itest::run_server_to_exit({"--config", bad_cfg}, &err), 2);
  EXPECT_NE(err.find("colour"), std::string::npos);
  EXPECT_EQ(itest::run_server_to_exit({"--help"}, &err), 0);
}

}  // namespace
