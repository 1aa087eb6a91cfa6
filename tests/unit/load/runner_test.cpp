// canopy-load's client loop end to end against the in-process fake server (loopback, no GL).
#include "load/runner.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "fake_server.hpp"

namespace cl = canopy::load;
using canopy::load::testing::FakeServer;
using canopy::load::testing::FakeServerConfig;

namespace {

cl::Options options(int port, double duration) {
  cl::Options o;
  o.url = "ws://127.0.0.1:" + std::to_string(port) + "/ws";
  EXPECT_TRUE(cl::parse_url(o.url, o.target));
  o.duration_s = duration;
  o.fps = 30.0;
  o.width = 64;
  o.height = 48;
  o.path = cl::PathKind::random;
  o.report = "unused.json";
  return o;
}

// A loopback port nobody listens on (bound then released).
int closed_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(a);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

}  // namespace

TEST(Runner, ClientsGetFramesAckThemAndMeasureLatency) {
  FakeServer server;
  ASSERT_GT(server.port(), 0);
  cl::Options o = options(server.port(), 2.0);
  o.verify = true;
  int progress_calls = 0;
  const cl::StepResult r = cl::run_step(o, 3, nullptr, [&](const cl::Progress&) { ++progress_calls; });
  EXPECT_GE(progress_calls, 2);
  ASSERT_EQ(r.per_client.size(), 3u);
  EXPECT_FALSE(cl::step_failed(r));
  std::uint64_t frames = 0, acks = 0;
  for (const cl::ClientStats& c : r.per_client) {
    SCOPED_TRACE(c.id);
    EXPECT_EQ(c.error_count(), 0) << c.last_error;
    EXPECT_GT(c.frames, 10u);                  // ~30 fps for 2 s
    EXPECT_EQ(c.verified, c.frames);           // --verify decoded each one
    EXPECT_GE(c.acks_sent + 2, c.frames);      // an ack per frame (last ones may be in flight)
    EXPECT_GT(c.cameras_sent, 20u);            // 30 cameras/s
    EXPECT_FALSE(c.latency_ms.empty());
    EXPECT_EQ(c.connects, 1);
    EXPECT_EQ(c.reconnects, 0);
    EXPECT_TRUE(c.close_codes.empty());
    frames += c.frames;
    acks += c.acks_sent;
  }
  EXPECT_EQ(server.connections(), 3u);
  EXPECT_GE(server.frames_sent(), frames);
  EXPECT_GT(server.acks_received(), 0u);
  EXPECT_LE(server.acks_received(), acks);
  const cl::Totals t = cl::totals(r);
  EXPECT_GT(t.fps, 3 * 10.0 / 2.0);
  EXPECT_GT(t.latency.count, 0u);
}

TEST(Runner, CookieGoesWithTheHandshake) {
  FakeServer server;
  ASSERT_GT(server.port(), 0);
  cl::Options o = options(server.port(), 0.5);
  const cl::StepResult plain = cl::run_step(o, 1, nullptr, {});
  EXPECT_FALSE(cl::step_failed(plain));
  EXPECT_EQ(server.last_cookie(), "");
  o.cookie = "canopy_route=0123abcd; other=x y";
  const cl::StepResult with = cl::run_step(o, 1, nullptr, {});
  EXPECT_FALSE(cl::step_failed(with));
  EXPECT_EQ(server.last_cookie(), "canopy_route=0123abcd; other=x y");
  EXPECT_EQ(server.connections(), 2u);
}

TEST(Runner, ServerErrorIsCountedAndFailsTheStep) {
  FakeServerConfig cfg;
  cfg.error_on_first_camera = true;
  FakeServer server(cfg);
  ASSERT_GT(server.port(), 0);
  const cl::StepResult r = cl::run_step(options(server.port(), 1.0), 2, nullptr, {});
  ASSERT_EQ(r.per_client.size(), 2u);
  for (const cl::ClientStats& c : r.per_client) {
    EXPECT_EQ(c.errors.count("out_of_range"), 1u);
    EXPECT_GT(c.frames, 0u);
  }
  EXPECT_TRUE(cl::step_failed(r));
}

TEST(Runner, DropWithoutReconnectIsAnError) {
  FakeServerConfig cfg;
  cfg.frames_per_connection = 5;
  FakeServer server(cfg);
  ASSERT_GT(server.port(), 0);
  const cl::StepResult r = cl::run_step(options(server.port(), 1.5), 1, nullptr, {});
  ASSERT_EQ(r.per_client.size(), 1u);
  const cl::ClientStats& c = r.per_client[0];
  EXPECT_EQ(c.errors.count("dropped"), 1u);
  ASSERT_EQ(c.close_codes.size(), 1u);
  EXPECT_EQ(c.close_codes[0], 1001);
  EXPECT_EQ(c.frames, 5u);
}

TEST(Runner, ReconnectWithBackoff) {
  FakeServerConfig cfg;
  cfg.frames_per_connection = 5;
  FakeServer server(cfg);
  ASSERT_GT(server.port(), 0);
  cl::Options o = options(server.port(), 2.5);
  o.reconnect = true;
  const cl::StepResult r = cl::run_step(o, 1, nullptr, {});
  const cl::ClientStats& c = r.per_client.at(0);
  EXPECT_EQ(c.error_count(), 0) << c.last_error;
  EXPECT_GE(c.reconnects, 2);
  EXPECT_EQ(c.connects, c.reconnects + 1);
  EXPECT_GE(c.frames, 15u);
  EXPECT_FALSE(cl::step_failed(r));
}

TEST(Runner, ServerFullCloseCodeRecorded) {
  FakeServerConfig cfg;
  cfg.refuse_all = true;
  FakeServer server(cfg);
  ASSERT_GT(server.port(), 0);
  const cl::StepResult r = cl::run_step(options(server.port(), 0.5), 1, nullptr, {});
  const cl::ClientStats& c = r.per_client.at(0);
  ASSERT_FALSE(c.close_codes.empty());
  EXPECT_EQ(c.close_codes[0], 1013);  // from bye: lws 4.1 delivers a 1013 close frame as 1002
  EXPECT_EQ(c.errors.count("bye_server_full"), 1u);
  EXPECT_TRUE(cl::step_failed(r));
}

TEST(Runner, NobodyListeningIsAConnectError) {
  const cl::StepResult r = cl::run_step(options(closed_port(), 0.5), 2, nullptr, {});
  for (const cl::ClientStats& c : r.per_client) {
    EXPECT_EQ(c.errors.count("connect_failed"), 1u);
    EXPECT_EQ(c.frames, 0u);
  }
  EXPECT_TRUE(cl::step_failed(r));
}
