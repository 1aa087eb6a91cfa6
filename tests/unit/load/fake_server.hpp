// A minimal protocol v1 server for canopy-load's tests (no GL): libwebsockets on its own
// thread, loopback, ephemeral port. Answers hello with welcome, streams a fixed JPEG at the
// requested rate echoing the latest camera seq, honours acks (2 in flight). Knobs make it
// misbehave: send an error, drop connections. Test-only; not a model of the real server.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace canopy::load::testing {

struct FakeServerConfig {
  int frames_per_connection = 0;  // > 0: close with 1001 after this many frames (reconnect tests)
  bool error_on_first_camera = false;  // send error{out_of_range} for the first camera
  bool refuse_all = false;             // bye{1013, server_full} + close 1013 after welcome
};

class FakeServer {
 public:
  explicit FakeServer(const FakeServerConfig& config = {});
  ~FakeServer();
  FakeServer(const FakeServer&) = delete;
  FakeServer& operator=(const FakeServer&) = delete;
  int port() const { return port_; }  // 0 when the server failed to start
  std::uint64_t frames_sent() const { return frames_sent_.load(); }
  std::uint64_t cameras_received() const { return cameras_.load(); }
  std::uint64_t acks_received() const { return acks_.load(); }
  std::uint64_t connections() const { return connections_.load(); }
  // The Cookie header of the latest WebSocket upgrade ("" when it had none).
  std::string last_cookie() const {
    std::lock_guard<std::mutex> lock(cookie_mutex_);
    return last_cookie_;
  }

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  std::thread thread_;
  int port_ = 0;
  std::atomic<std::uint64_t> frames_sent_{0}, cameras_{0}, acks_{0}, connections_{0};
  mutable std::mutex cookie_mutex_;
  std::string last_cookie_;  // cookie_mutex_
  friend struct Impl;
};

}  // namespace canopy::load::testing
