// Hostile input against a running canopy-server (issue 9). Every case runs while a well-behaved
// "witness" client streams in a thread of its own; after each case the test checks that
// /healthz still answers 200 and that the witness kept receiving frames.
//
//   VectorCases      every invalid client message of protocol/vectors/client-invalid.json, sent on
//                    a fresh session: its named error code; fatal codes close with their code;
//                    otherwise the session goes on (a good camera after it still gets its frame).
//   ServerCases      a table of what the vectors cannot express: messages before hello, binary
//                    messages, server limits (sizes 0 / 100000, fps, quality), camera floods,
//                    repeated errors (error budget), fragmented and unknown-opcode frames.
//   Timeouts         idle session (no message: 1008 idle_timeout), half-open peer (no PONG:
//                    dropped), a client that never reads (bounded memory, witness keeps its rate).
//   Storm            hundreds of connects / disconnects of every kind (TCP only, HTTP, upgrade,
//                    hello then gone mid-frame): RSS and file descriptors before / after.
//   Extremes         cameras far outside the scene, inside a trunk, on its bounding cylinder,
//                    straight up / down, FOV 1 and 179: frames keep coming, no NaN in the engine.
//   StaticFiles      traversal (plain and encoded), long URLs, methods, types, security headers.
// The server runs two render threads (--render-threads 2): the witness is drawn by one, and the
// probe sessions that come and go mostly by the other, so every case also checks that
// sessions joining and leaving one thread never stall the other's.
// Numbers (cases, RSS, fds, frame rates) are printed as "[hostile] ..." lines for the notes.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "engine/forest.hpp"
#include "itest_session.hpp"
#include "vectors.hpp"
#include "ws_client.hpp"

namespace {

using namespace canopy;
using itest::Clock;
using itest::Frame;
using itest::Session;
using itest::WsClient;
using itest::WsMessage;
using nlohmann::json;
namespace proto = canopy::protocol;
using namespace std::chrono_literals;

constexpr int kMaxCameraRate = 60;
constexpr int kIdleTimeoutS = 8;  // well above kHalfOpenS: the two timeouts must not be confused
constexpr int kHalfOpenS = 4;

int ms_since(Clock::time_point t) {
  return int(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t).count());
}

// /proc figures of the server process.
long rss_kb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}
long fd_count(pid_t pid) {
  std::error_code ec;
  long n = 0;
  for (auto it = std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec);
       !ec && it != std::filesystem::directory_iterator(); it.increment(ec))
    ++n;
  return ec ? -1 : n;
}

// Opens a TCP connection to the server and closes it without sending a byte.
void tcp_touch(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(std::uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  (void)::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::close(fd);
}

// A Prometheus counter from /metrics (-1 when absent).
double metric(int port, const std::string& name) {
  return itest::metric_value(itest::http_request(port, "GET", "/metrics").body, name);
}

// The well-behaved client: a camera every 50 ms, a ping every second, every frame acked.
class Witness {
 public:
  void start(int port) {
    thread_ = std::thread([this, port] { run(port); });
    const auto t0 = Clock::now();
    while (frames_ < 3 && ms_since(t0) < 60000 && !dead_) std::this_thread::sleep_for(20ms);
  }
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  ~Witness() { stop(); }
  int frames() const { return frames_; }
  int errors() const { return errors_; }
  bool dead() const { return dead_; }
  // Frames received in the next `ms` milliseconds.
  int frames_during(int ms) const {
    const int f0 = frames_;
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    return frames_ - f0;
  }
  // Waits until `n` more frames arrived (false after `timeout_ms`).
  bool more_frames(int n, int timeout_ms = 15000) const {
    const int f0 = frames_;
    const auto t0 = Clock::now();
    while (frames_ < f0 + n && !dead_ && ms_since(t0) < timeout_ms)
      std::this_thread::sleep_for(10ms);
    return frames_ >= f0 + n;
  }

 private:
  void run(int port) {
    Session s;
    if (!s.hello(port, 160, 120)) {
      dead_ = true;
      return;
    }
    std::uint32_t seq = 0;
    auto next_camera = Clock::now(), next_ping = Clock::now();
    while (!stop_) {
      const auto now = Clock::now();
      if (now >= next_camera) {
        ++seq;
        s.send(itest::camera(seq, 30.0 - double(seq % 40) * 0.25, double(seq % 360)));
        next_camera = now + 50ms;
      }
      if (now >= next_ping) {
        s.send(proto::Ping{});
        next_ping = now + 1s;
      }
      if (s.frame_where([](const Frame&) { return true; }, 20, false)) ++frames_;
      for (const auto& t : s.texts)
        if (std::holds_alternative<proto::ServerError>(t)) ++errors_;
      s.texts.clear();
      if (!s.ws.open()) {
        dead_ = true;
        return;
      }
    }
  }
  std::thread thread_;
  std::atomic<bool> stop_{false}, dead_{false};
  std::atomic<int> frames_{0}, errors_{0};
};

class Hostile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = new itest::ServerProcess;
    ASSERT_TRUE(
        server_->start({"--scene", itest::tiny_scene(), "--max-sessions", "12", "--target-fps",
                        "30", "--max-camera-rate", std::to_string(kMaxCameraRate), "--idle-timeout",
                        std::to_string(kIdleTimeoutS), "--half-open", std::to_string(kHalfOpenS),
                        "--render-threads", "2"}));
    witness_ = new Witness;
    witness_->start(server_->port());
    ASSERT_FALSE(witness_->dead());
  }
  static void TearDownTestSuite() {
    if (witness_) {
      EXPECT_FALSE(witness_->dead()) << "the witness session was lost";
      EXPECT_EQ(witness_->errors(), 0) << "the witness got error messages";
      std::printf("[hostile] witness: %d frames, %d errors over the whole suite\n",
                  witness_->frames(), witness_->errors());
      delete witness_;
      witness_ = nullptr;
    }
    const auto m = itest::http_request(port(), "GET", "/metrics");
    std::printf("[hostile] frames by render thread: %.0f / %.0f\n",
                itest::metric_value(m.body, "canopy_render_thread_frames_total{thread=\"0\"}"),
                itest::metric_value(m.body, "canopy_render_thread_frames_total{thread=\"1\"}"));
    EXPECT_EQ(server_->stop(SIGTERM), 0);
    delete server_;
    server_ = nullptr;
  }
  static int port() { return server_->port(); }

  // After every case: the server is healthy and the witness still streams.
  static void expect_still_serving(const std::string& what) {
    const auto h = itest::http_request(port(), "GET", "/healthz");
    EXPECT_EQ(h.status, 200) << "after " << what << ": " << h.body;
    EXPECT_TRUE(witness_->more_frames(2)) << "after " << what << ": the witness got no frames";
    EXPECT_FALSE(witness_->dead()) << "after " << what;
  }

  static itest::ServerProcess* server_;
  static Witness* witness_;
};
itest::ServerProcess* Hostile::server_ = nullptr;
Witness* Hostile::witness_ = nullptr;

// Everything read from a probe session until it closed or `timeout_ms` passed.
struct Outcome {
  std::vector<std::string> errors;  // error codes, in order
  std::vector<bool> fatal;
  std::vector<std::string> bye_reasons;
  std::optional<int> close_code;
};

// Reads until `want_errors` error messages (and, when `want_close`, the close) were seen.
Outcome read_outcome(Session& s, std::size_t want_errors, bool want_close, int timeout_ms = 8000) {
  Outcome o;
  const auto t0 = Clock::now();
  std::size_t seen = 0;
  while (ms_since(t0) < timeout_ms) {
    for (; seen < s.texts.size(); ++seen) {
      if (const auto* e = std::get_if<proto::ServerError>(&s.texts[seen])) {
        o.errors.emplace_back(proto::to_string(e->code));
        o.fatal.push_back(e->fatal);
      } else if (const auto* b = std::get_if<proto::Bye>(&s.texts[seen])) {
        o.bye_reasons.push_back(b->reason);
      }
    }
    if (s.close_code || !s.ws.open()) break;
    if (!want_close && o.errors.size() >= want_errors) break;
    if (auto f = s.frame_where([](const Frame&) { return true; }, 50, false))
      s.frames.push_back(*f);
  }
  o.close_code = s.close_code;
  return o;
}

// A good camera after the case: the session still works.
bool session_still_works(Session& s, std::uint32_t seq) {
  s.send(itest::camera(seq, 25.0));
  return s.frame_where([seq](const Frame& f) { return f.h.camera_seq == seq; }, 15000).has_value();
}

// ---------------------------------------------------------------- the shared vectors
TEST_F(Hostile, VectorCases) {
  const json cases = proto::testing::load_vectors("client-invalid.json");
  int n = 0, fatal_n = 0;
  for (const auto& c : cases) {
    const std::string name = c.at("name").get<std::string>();
    const std::string raw = proto::testing::expand_raw(c);
    const std::string code = c.at("code").get<std::string>();
    SCOPED_TRACE("vector " + name);
    // A hello-shaped message is sent first (after a hello it would be duplicate_hello).
    const bool as_hello = raw.rfind(R"({"type":"hello")", 0) == 0;
    Session s;
    if (as_hello) {
      ASSERT_EQ(s.ws.connect(port()), 101);
    } else {
      ASSERT_TRUE(s.hello(port(), 64, 48));
    }
    const bool sent = s.ws.send_text(raw);  // a fatal one may be cut short by the server's close
    const auto ec = proto::error_code_from_string(code);
    ASSERT_TRUE(ec.has_value()) << code;
    const proto::ErrorPolicy policy = proto::error_policy(*ec);
    if (!policy.fatal) {
      ASSERT_TRUE(sent);
    }
    const Outcome o = read_outcome(s, 1, policy.fatal);
    ASSERT_FALSE(o.errors.empty()) << "no error reply";
    EXPECT_EQ(o.errors.front(), code);
    EXPECT_EQ(o.fatal.front(), policy.fatal);
    if (policy.fatal) {
      ++fatal_n;
      EXPECT_EQ(o.close_code, int(policy.close));
      ASSERT_FALSE(o.bye_reasons.empty());
      EXPECT_EQ(o.bye_reasons.front(), code);
    } else if (as_hello) {
      // The bad hello was dropped: a good one still opens the session.
      proto::Hello h;
      h.width = 64;
      h.height = 48;
      s.send(h);
      EXPECT_TRUE(s.text_of<proto::Welcome>(10000).has_value());
      EXPECT_TRUE(session_still_works(s, 7));
    } else {
      EXPECT_TRUE(session_still_works(s, 7));
    }
    s.ws.close_socket();
    expect_still_serving(name);
    ++n;
  }
  std::printf("[hostile] vectors: %d invalid messages (%d fatal) against the server\n", n, fatal_n);
  EXPECT_GE(n, 100);
}

// ---------------------------------------------------------------- the server's own table
struct Send {
  Send(int op, std::string p, bool f = true, int n = 1)
      : opcode(op), payload(std::move(p)), fin(f), repeat(n) {}
  int opcode;  // 0x1 text, 0x2 binary, 0x0 continuation, other: raw opcode
  std::string payload;
  bool fin;
  int repeat;
};

struct Case {
  Case(std::string n, bool h, std::vector<Send> s, std::vector<std::string> e, bool x = true,
       int c = 0, std::string b = "")
      : name(std::move(n)),
        hello_first(h),
        sends(std::move(s)),
        errors(std::move(e)),
        exact(x),
        close(c),
        bye(std::move(b)) {}
  std::string name;
  bool hello_first;  // hello (64x48) before the sends
  std::vector<Send> sends;
  std::vector<std::string> errors;  // expected error codes, in order (a prefix when !exact)
  bool exact;
  int close;        // expected close code; 0: the session goes on
  std::string bye;  // expected bye reason (when closing)
};

std::string camera_json(std::uint32_t seq, const std::string& pos = "[0,6,25]",
                        const std::string& yaw = "0", const std::string& pitch = "-5",
                        const std::string& fov = "60") {
  return R"({"type":"camera","seq":)" + std::to_string(seq) + R"(,"pos":)" + pos + R"(,"yaw":)" +
         yaw + R"(,"pitch":)" + pitch + R"(,"fov":)" + fov + "}";
}
std::string hello_json(const std::string& w, const std::string& h) {
  return R"({"type":"hello","version":1,"width":)" + w + R"(,"height":)" + h + "}";
}
std::string settings_json(const std::string& body) {
  return R"({"type":"settings",)" + body + "}";
}

std::vector<Case> server_cases() {
  const std::string bad = "not json";
  std::vector<Case> t = {
      {"camera before hello", false, {{0x1, camera_json(1)}}, {"hello_required"}},
      {"ping before hello", false, {{0x1, R"({"type":"ping","id":1})"}}, {"hello_required"}},
      {"ack before hello", false, {{0x1, R"({"type":"ack","frame":1})"}}, {"hello_required"}},
      {"eleven messages before hello",
       false,
       {{0x1, R"({"type":"ping"})", true, 11}},
       std::vector<std::string>(10, "hello_required"),
       true,
       1008,
       "error_limit"},
      {"binary before hello",
       false,
       {{0x2, "\x01\x02\x03"}},
       {"binary_not_allowed"},
       true,
       1003,
       "binary_not_allowed"},
      {"binary after hello",
       true,
       {{0x2, std::string(1000, 'b')}},
       {"binary_not_allowed"},
       true,
       1003,
       "binary_not_allowed"},
      {"hello width 0", false, {{0x1, hello_json("0", "240")}}, {"out_of_range"}},
      {"hello width 100000", false, {{0x1, hello_json("100000", "240")}}, {"out_of_range"}},
      {"hello height -1", false, {{0x1, hello_json("320", "-1")}}, {"out_of_range"}},
      {"hello above the server's max_width",
       false,
       {{0x1, hello_json("4096", "240")}},
       {"out_of_range"}},
      {"hello width 1e308", false, {{0x1, hello_json("1e308", "240")}}, {"out_of_range"}},
      {"hello width 320.5", false, {{0x1, hello_json("320.5", "240")}}, {"bad_type"}},
      {"hello version 2",
       false,
       {{0x1, R"({"type":"hello","version":2,"width":64,"height":48})"}},
       {"version_unsupported"},
       true,
       1008,
       "version_unsupported"},
      {"duplicate hello", true, {{0x1, hello_json("64", "48")}}, {"duplicate_hello"}},
      {"settings width 0", true, {{0x1, settings_json(R"("width":0)")}}, {"out_of_range"}},
      {"settings width 100000",
       true,
       {{0x1, settings_json(R"("width":100000)")}},
       {"out_of_range"}},
      {"settings height 100000",
       true,
       {{0x1, settings_json(R"("height":100000)")}},
       {"out_of_range"}},
      {"settings target_fps 0",
       true,
       {{0x1, settings_json(R"("target_fps":0)")}},
       {"out_of_range"}},
      {"settings target_fps above the server's max",
       true,
       {{0x1, settings_json(R"("target_fps":200)")}},
       {"out_of_range"}},
      {"settings quality above the server's max",
       true,
       {{0x1, settings_json(R"("quality":100)")}},
       {"out_of_range"}},
      {"settings mode unknown",
       true,
       {{0x1, settings_json(R"("mode":"wireframe")")}},
       {"out_of_range"}},
      {"camera pos 1e308", true, {{0x1, camera_json(2, "[1e308,0,0]")}}, {"out_of_range"}},
      {"camera pos -1e308", true, {{0x1, camera_json(2, "[0,-1e308,0]")}}, {"out_of_range"}},
      {"camera pos 1e309", true, {{0x1, camera_json(2, "[0,0,1e309]")}}, {"not_finite"}},
      {"camera yaw 1e309", true, {{0x1, camera_json(2, "[0,6,25]", "1e309")}}, {"not_finite"}},
      {"camera yaw NaN literal", true, {{0x1, camera_json(2, "[0,6,25]", "NaN")}}, {"bad_json"}},
      {"camera pitch Infinity literal",
       true,
       {{0x1, camera_json(2, "[0,6,25]", "0", "Infinity")}},
       {"bad_json"}},
      {"camera pitch 90", true, {{0x1, camera_json(2, "[0,6,25]", "0", "90")}}, {"out_of_range"}},
      {"camera fov 0", true, {{0x1, camera_json(2, "[0,6,25]", "0", "0", "0")}}, {"out_of_range"}},
      {"camera fov 180",
       true,
       {{0x1, camera_json(2, "[0,6,25]", "0", "0", "180")}},
       {"out_of_range"}},
      {"camera fov 1e-320 (denormal)",
       true,
       {{0x1, camera_json(2, "[0,6,25]", "0", "0", "1e-320")}},
       {"out_of_range"}},
      {"camera seq 2^32",
       true,
       {{0x1, R"({"type":"camera","seq":4294967296,"pos":[0,6,25],"yaw":0,"pitch":-5,"fov":60})"}},
       {"out_of_range"}},
      {"unknown type", true, {{0x1, R"({"type":"teleport","to":[0,0,0]})"}}, {"unknown_type"}},
      {"server-direction type", true, {{0x1, R"({"type":"welcome"})"}}, {"unknown_type"}},
      {"10 MB text message",
       true,
       {{0x1, std::string(10 << 20, ' ')}},
       {"too_large"},
       true,
       1009,
       "too_large"},
      {"10 MB in 160 fragments", true, {}, {"too_large"}, true, 1009, "too_large"},
      {"burst of 100 cameras (rate limited)", true, {}, {"rate_limited"}, false},
      {"flood of 1000 cameras (budget exhausted)",
       true,
       {},
       {"rate_limited"},
       false,
       1008,
       "error_limit"},
      {"eleven bad messages (error budget)",
       true,
       {{0x1, bad, true, 11}},
       std::vector<std::string>(10, "bad_json"),
       true,
       1008,
       "error_limit"},
      {"valid message in three fragments",
       true,
       {{0x1, R"({"type":"sett)", false},
        {0x0, R"(ings","quality)", false},
        {0x0, R"(":50})", true}},
       {}},
      {"unknown opcode 0x3", true, {{0x3, "x"}}, {}, true, 1002, ""},
      {"continuation without a start", true, {{0x0, "x"}}, {}, true, 1002, ""},
  };
  // Generated sends.
  for (Case& c : t) {
    if (c.name == "10 MB in 160 fragments") {
      const std::string chunk(64 << 10, 'x');
      c.sends.push_back({0x1, chunk, false});
      for (int i = 1; i < 159; ++i) c.sends.push_back({0x0, chunk, false});
      c.sends.push_back({0x0, chunk, true});
    }
    if (c.name.rfind("burst of 100", 0) == 0)
      for (std::uint32_t i = 0; i < 100; ++i) c.sends.push_back({0x1, camera_json(100 + i)});
    if (c.name.rfind("flood of 1000", 0) == 0)
      for (std::uint32_t i = 0; i < 1000; ++i) c.sends.push_back({0x1, camera_json(100 + i)});
  }
  return t;
}

TEST_F(Hostile, ServerCases) {
  int n = 0;
  for (const Case& c : server_cases()) {
    SCOPED_TRACE("case " + c.name);
    Session s;
    if (c.hello_first) {
      ASSERT_TRUE(s.hello(port(), 64, 48));
    } else {
      ASSERT_EQ(s.ws.connect(port()), 101);
    }
    for (const Send& m : c.sends)
      for (int i = 0; i < m.repeat; ++i)
        if (!s.ws.send_frame(m.opcode, m.payload, m.fin)) break;  // the server may close mid-way
    const Outcome o = read_outcome(s, c.errors.size(), c.close != 0, 10000);
    if (c.exact) {
      EXPECT_EQ(o.errors, c.errors);
    } else {
      ASSERT_GE(o.errors.size(), c.errors.size());
      EXPECT_TRUE(std::equal(c.errors.begin(), c.errors.end(), o.errors.begin()));
    }
    if (c.close) {
      EXPECT_EQ(o.close_code, c.close);
      if (!c.bye.empty()) {
        ASSERT_FALSE(o.bye_reasons.empty());
        EXPECT_EQ(o.bye_reasons.back(), c.bye);
      }
    } else {
      EXPECT_FALSE(o.close_code.has_value()) << "closed with " << o.close_code.value_or(0);
      if (!c.hello_first) {
        proto::Hello h;
        h.width = 64;
        h.height = 48;
        s.send(h);
        EXPECT_TRUE(s.text_of<proto::Welcome>(10000).has_value());
      }
      if (c.name.rfind("burst", 0) == 0)
        std::this_thread::sleep_for(1100ms);  // a fresh rate window
      EXPECT_TRUE(session_still_works(s, 5000));
    }
    s.ws.close_socket();
    expect_still_serving(c.name);
    ++n;
  }
  std::printf("[hostile] server table: %d cases\n", n);
}

// ---------------------------------------------------------------- timeouts and slow readers
TEST_F(Hostile, IdleSessionClosedWith1008) {
  const double before = metric(port(), "canopy_sessions_idle_timeout_total");
  Session s;
  ASSERT_TRUE(s.hello(port(), 64, 48));
  // Reads (and answers WebSocket PINGs) but sends no protocol message: not half-open, just idle.
  const auto t0 = Clock::now();
  const auto code = s.wait_close((kIdleTimeoutS + 4) * 1000);
  const int waited = ms_since(t0);
  EXPECT_EQ(code, 1008);
  EXPECT_GE(waited, (kIdleTimeoutS - 1) * 1000);
  bool idle_bye = false;
  for (const auto& t : s.texts)
    if (const auto* b = std::get_if<proto::Bye>(&t)) idle_bye = b->reason == "idle_timeout";
  EXPECT_TRUE(idle_bye);
  EXPECT_EQ(metric(port(), "canopy_sessions_idle_timeout_total"), before + 1);
  std::printf("[hostile] idle session closed 1008 after %.1f s (idle_timeout %d s)\n",
              waited / 1000.0, kIdleTimeoutS);
  expect_still_serving("idle timeout");
}

TEST_F(Hostile, HalfOpenPeerIsDropped) {
  const auto sessions = [] {
    const auto r = itest::http_request(port(), "GET", "/healthz");
    return json::parse(r.body).at("sessions").get<int>();
  };
  const int base = sessions();
  Session s;
  ASSERT_TRUE(s.hello(port(), 64, 48));
  EXPECT_EQ(sessions(), base + 1);
  // From now on the peer is silent: no reads (so no PONG), no writes; its socket stays open here.
  const auto t0 = Clock::now();
  while (sessions() > base && ms_since(t0) < (kHalfOpenS + 6) * 1000)
    std::this_thread::sleep_for(200ms);
  const int took = ms_since(t0);
  EXPECT_EQ(sessions(), base) << "the half-open session was not dropped";
  EXPECT_LT(took, (kIdleTimeoutS - 1) * 1000)
      << "dropped by the idle timeout, not the half-open check";
  EXPECT_TRUE(s.ws.open());  // we never closed it
  std::printf("[hostile] half-open peer dropped after %.1f s (half_open %d s)\n", took / 1000.0,
              kHalfOpenS);
  expect_still_serving("half-open");
}

TEST_F(Hostile, ClientThatNeverReadsStaysBounded) {
  const pid_t pid = server_->pid();
  const int base_rate = witness_->frames_during(3000);
  const long rss0 = rss_kb(pid);
  // Three clients at 800x600 that send cameras but never read a byte.
  std::vector<std::unique_ptr<WsClient>> mute;
  for (int i = 0; i < 3; ++i) {
    auto c = std::make_unique<WsClient>();
    ASSERT_EQ(c->connect(port()), 101);
    c->send_text(hello_json("800", "600"));
    mute.push_back(std::move(c));
  }
  long rss_max = rss0;
  int during = 0;
  for (int k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < mute.size(); ++i)
      mute[i]->send_text(camera_json(std::uint32_t(k + 1), "[0,6,20]", std::to_string(k * 20)));
    during += witness_->frames_during(1000);
    rss_max = std::max(rss_max, rss_kb(pid));
  }
  const long grow_kb = rss_max - rss0;
  std::printf(
      "[hostile] 3 never-reading 800x600 clients: witness %d frames/3 s before, %d during; "
      "server RSS %ld -> max %ld kB (+%ld kB)\n",
      base_rate, during, rss0, rss_max, grow_kb);
  // At most two frames in flight each (2 x 3 x 800x600 JPEG, well under 1 MB) plus a view each
  // and one 800x600 framebuffer; 64 MB is the generous bound.
  EXPECT_LT(grow_kb, 64 * 1024);
  EXPECT_GE(during, base_rate / 2) << "the witness lost its frame rate";
  mute.clear();
  expect_still_serving("never-reading clients");
}

// ---------------------------------------------------------------- connection storm
TEST_F(Hostile, ConnectionStorm) {
  const pid_t pid = server_->pid();
  auto one_round = [&](int i) {
    switch (i % 6) {
      case 0:  // TCP connect, nothing sent, closed
        tcp_touch(port());
        break;
      case 1: {  // upgrade, then gone without a close frame
        WsClient c;
        c.connect(port());
        break;
      }
      case 2: {  // hello, then gone right away (often mid-frame)
        WsClient c;
        if (c.connect(port()) == 101) c.send_text(hello_json("320", "240"));
        std::this_thread::sleep_for(std::chrono::milliseconds(5 + i % 30));
        break;
      }
      case 3: {  // hello, one frame read, close 1000
        Session s;
        if (s.hello(port(), 64, 48)) s.any_frame(5000);
        s.ws.send_frame(0x8, std::string("\x03\xe8", 2));
        break;
      }
      case 4: {  // garbage instead of an HTTP request
        itest::http_request(port(), "BREW", "/coffee\x01\x02", 2000);
        break;
      }
      default: {  // half a WebSocket frame, then gone
        WsClient c;
        if (c.connect(port()) == 101) c.send_text(hello_json("64", "48"));
        c.send_frame(0x1, std::string(300, 'x'), false);
        break;
      }
    }
  };
  for (int i = 0; i < 60; ++i) one_round(i);  // warm-up: allocator pools, lws buffers
  std::this_thread::sleep_for(1500ms);
  const long rss0 = rss_kb(pid), fd0 = fd_count(pid);
  const auto t0 = Clock::now();
  constexpr int kRounds = 600;
  for (int i = 0; i < kRounds; ++i) {
    one_round(i);
    if (i % 100 == 99) {
      EXPECT_EQ(itest::http_request(port(), "GET", "/healthz").status, 200) << "round " << i;
    }
  }
  const double secs = ms_since(t0) / 1000.0;
  // Let the server notice every dead socket (closes, half-open frames time out).
  std::this_thread::sleep_for(std::chrono::seconds(kHalfOpenS + 2));
  const long rss1 = rss_kb(pid), fd1 = fd_count(pid);
  std::printf(
      "[hostile] storm: %d connections in %.1f s; server RSS %ld -> %ld kB (%+ld kB), fds %ld -> "
      "%ld\n",
      kRounds, secs, rss0, rss1, rss1 - rss0, fd0, fd1);
  EXPECT_LE(fd1, fd0 + 1);
#if defined(__SANITIZE_ADDRESS__)
  // ASAN keeps freed memory in quarantine (RSS grows by design); LeakSanitizer checks the
  // server's exit instead (a leak fails its exit status at TearDown).
  std::printf("[hostile] (address sanitizer build: RSS bound not checked, LSAN checks leaks)\n");
#else
  EXPECT_LT(rss1 - rss0, 16 * 1024);  // no per-connection growth (600 x 27 kB would be 16 MB)
#endif
  expect_still_serving("connection storm");
}

// ---------------------------------------------------------------- numerical extremes
TEST_F(Hostile, NumericalExtremesKeepFramesComing) {
  std::string err;
  const auto forest = engine::Forest::load(itest::tiny_scene(), err);
  ASSERT_TRUE(forest) << err;
  ASSERT_FALSE(forest->cylinders().empty());
  const scene::Cylinder& cyl = forest->cylinders().front();
  const glm::vec3 foot = cyl.centre - glm::vec3(0.0f, cyl.height * 0.5f, 0.0f);  // the trunk's foot
  const glm::dvec3 b(foot);
  auto v3 = [](double x, double y, double z) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "[%.17g,%.17g,%.17g]", x, y, z);
    return std::string(buf);
  };
  struct Pose {
    const char* what;
    std::string pos, yaw, pitch, fov;
  };
  const double r = double(cyl.radius), h = double(cyl.height);
  const std::vector<Pose> poses = {
      {"inside the first trunk, level", v3(b.x, b.y + 1.0, b.z), "0", "0", "60"},
      {"inside the trunk, straight up", v3(b.x, b.y + 0.5, b.z), "0", "89.9", "60"},
      {"inside the trunk, straight down", v3(b.x, b.y + 0.5, b.z), "0", "-89.9", "60"},
      {"exactly on the bounding cylinder", v3(b.x + r, b.y + h * 0.5, b.z), "90", "0", "60"},
      {"a hair outside the cylinder", v3(b.x + r * (1 + 1e-6), b.y + h * 0.5, b.z), "90", "0",
       "60"},
      {"above the crown, straight down", v3(b.x, b.y + h + 0.01, b.z), "0", "-89.9", "60"},
      {"at the top of the cylinder", v3(b.x, b.y + h, b.z), "0", "0", "60"},
      {"at ground level, straight up", v3(b.x + 0.01, b.y, b.z), "45", "89.9", "120"},
      {"fov 1", v3(0, 6, 30), "0", "-5", "1"},
      {"fov 179", v3(0, 6, 30), "0", "-5", "179"},
      {"fov 179 inside the trunk", v3(b.x, b.y + 1.0, b.z), "0", "0", "179"},
      {"far outside: 1e6 on every axis", v3(1e6, 1e6, 1e6), "-135", "-35", "60"},
      {"far outside: -1e6, looking away", v3(-1e6, 5, -1e6), "45", "0", "60"},
      {"far below the ground, looking up", v3(0, -1e6, 0), "0", "89.9", "60"},
      {"1e6 with fov 1", v3(1e6, 10, 0), "90", "0", "1"},
      {"huge yaw 1e300", v3(0, 6, 30), "1e300", "-5", "60"},
      {"denormal position", v3(1e-310, 6, -1e-310), "-1e-310", "1e-310", "60"},
      {"pitch exactly -89.9 at 1e6", v3(1e6, 1e6, -1e6), "0", "-89.9", "179"},
  };
  Session s;
  ASSERT_TRUE(s.hello(port(), 160, 120));
  std::uint32_t seq = 10;
  int ok = 0;
  for (const char* mode : {"impostor", "true"}) {
    s.ws.send_text(settings_json(std::string(R"("mode":")") + mode + "\""));
    for (const Pose& p : poses) {
      SCOPED_TRACE(std::string(p.what) + " (" + mode + ")");
      ++seq;
      ASSERT_TRUE(s.ws.send_text(camera_json(seq, p.pos, p.yaw, p.pitch, p.fov)));
      const auto f =
          s.frame_where([seq](const Frame& fr) { return fr.h.camera_seq == seq; }, 20000);
      ASSERT_TRUE(f.has_value()) << "no frame for this camera";
      EXPECT_EQ(f->jpeg_w, 160);
      EXPECT_EQ(f->jpeg_h, 120);
      for (const auto& t : s.texts) {
        const auto* e = std::get_if<proto::ServerError>(&t);
        EXPECT_EQ(e, nullptr) << (e ? e->message : "");
      }
      s.texts.clear();
      ++ok;
    }
  }
  EXPECT_EQ(metric(port(), "canopy_render_nonfinite_camera_total"), 0.0)
      << "a non-finite pose reached the engine";
  std::printf("[hostile] extremes: %d poses (impostor and true), every one framed, 0 non-finite\n",
              ok);
  expect_still_serving("numerical extremes");
}

// ---------------------------------------------------------------- static files and methods
TEST_F(Hostile, StaticFilesRefuseAndLabel) {
  struct Http {
    const char* method;
    std::string target;
    std::vector<int> status;  // any of these
    const char* type;         // expected content-type prefix, "" = any
  };
  // Traversal: lws normalises "/../" and "%2f" itself (-> a path inside the root, 404); what
  // reaches our resolver with ".." left in it is refused (403). Either way nothing outside.
  const std::vector<int> refused = {403, 404};
  const std::vector<Http> table = {
      {"GET", "/", {200}, "text/html"},
      {"GET", "/index.html", {200}, "text/html"},
      {"HEAD", "/", {200}, "text/html"},
      {"HEAD", "/healthz", {200}, "application/json"},
      {"HEAD", "/no-such-file.js", {404}, ""},
      {"GET", "/protocol/canopy-protocol.mjs", {200}, "text/javascript"},
      {"GET", "/healthz", {200}, "application/json"},
      {"GET", "/metrics", {200}, "text/plain"},
      {"GET", "/ws", {400}, ""},
      {"GET", "/no-such-file.js", {404}, ""},
      {"GET", "/../etc/passwd", refused, ""},
      {"GET", "/../../../../../../etc/passwd", refused, ""},
      {"GET", "/..%2f..%2fetc%2fpasswd", refused, ""},
      {"GET", "/%2e%2e/%2e%2e/etc/passwd", refused, ""},
      {"GET", "/%2E%2E%2F%2E%2E%2Fetc%2Fpasswd", refused, ""},
      {"GET", "/%252e%252e/etc/passwd", refused, ""},
      {"GET", "/....//....//etc/passwd", refused, ""},
      {"GET", "/..\\..\\etc\\passwd", refused, ""},
      {"GET", "/%c0%ae%c0%ae/etc/passwd", {400, 403, 404}, ""},
      {"GET", "//etc/passwd", refused, ""},
      // A decoded NUL: lws ends the path there ("/%00" is "/") or drops the request (status 0).
      {"GET", "/%00", {0, 200, 400}, ""},
      {"GET", "/index.html%00.js", {0, 400}, ""},
      {"GET", "/" + std::string(2000, 'a'), {414}, ""},
      {"GET", "/?" + std::string(4000, 'q'), {414}, ""},
      {"POST", "/", {405}, ""},
      {"PUT", "/index.html", {405}, ""},
      {"DELETE", "/index.html", {405}, ""},
      {"OPTIONS", "/", {405}, ""},
      {"PATCH", "/", {405}, ""},
  };
  int n = 0;
  for (const Http& q : table) {
    SCOPED_TRACE(std::string(q.method) + " " + q.target.substr(0, 60));
    const auto r = itest::http_request(port(), q.method, q.target);
    EXPECT_NE(std::find(q.status.begin(), q.status.end(), r.status), q.status.end()) << r.head;
    if (r.status == 200 || r.status == 403 || r.status == 404 || r.status == 405) {
      EXPECT_TRUE(r.has_header("x-content-type-options: nosniff")) << r.head;
      EXPECT_NE(r.head.find("content-security-policy: default-src 'self'"), std::string::npos)
          << r.head;
    }
    if (*q.type) {
      EXPECT_NE(r.head.find(std::string("content-type: ") + q.type), std::string::npos) << r.head;
    }
    if (std::string(q.method) == "HEAD") {
      EXPECT_TRUE(r.body.empty());
    }
    EXPECT_EQ(r.body.find("root:"), std::string::npos);
    ++n;
  }
  // Unknown and malformed methods may be refused by lws itself (no response, or 4xx) but must not
  // hurt the server.
  for (const char* m : {"TRACE", "BREW", "G\x01T", ""}) itest::http_request(port(), m, "/", 2000);
  std::printf("[hostile] static: %d requests\n", n);
  expect_still_serving("static files");
}

}  // namespace
