// Minimal blocking HTTP/WebSocket client and a canopy-server process fixture for the
// integration tests. Raw sockets on purpose: tests must be able to send what a well-behaved
// library never would (bad frames, binary messages, no subprotocol). Loopback only.
// Single-threaded: one client object per test thread.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace canopy::itest {

struct HttpResponse {
  int status = 0;
  std::string head;  // status line + headers, lower-cased
  std::string body;
  bool has_header(std::string_view name_colon_value) const;  // e.g. "x-content-type-options: nosniff"
};
// Sends `raw_target` verbatim (no normalisation), so "/../x" reaches the server as written.
HttpResponse http_request(int port, const std::string& method, const std::string& raw_target, int timeout_ms = 5000);

struct WsMessage {
  enum Kind { none, text, binary, close } kind = none;
  std::string data;
  int close_code = 0;
};

class WsClient {
 public:
  WsClient() = default;
  ~WsClient();
  WsClient(const WsClient&) = delete;
  WsClient& operator=(const WsClient&) = delete;

  // Returns the HTTP status of the upgrade (101 on success, 0 when no answer).
  int connect(int port, const std::string& target = "/ws", const std::string& subprotocol = "canopy.v1",
              const std::string& origin = "");
  bool send_text(std::string_view text) { return send_frame(0x1, text); }
  bool send_binary(std::string_view data) { return send_frame(0x2, data); }
  bool send_frame(int opcode, std::string_view payload, bool fin = true);
  // Next data/close message; answers pings; `none` on timeout or a dead socket.
  WsMessage recv(int timeout_ms);
  void close_socket();
  bool open() const { return fd_ >= 0; }

 private:
  bool fill(int timeout_ms);
  int fd_ = -1;
  std::string in_;
};

// Starts canopy-server with `args` (plus --port 0 --host 127.0.0.1) and waits for its
// "serving http://127.0.0.1:PORT/" line.
class ServerProcess {
 public:
  ~ServerProcess();
  bool start(const std::vector<std::string>& args, int timeout_ms = 120000);
  // When set before start(): the server's stderr (and, after the serving line, stdout) is
  // appended to this file, so a test can inspect what the server logged.
  std::string log_path;
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  // Sends `sig`, waits; returns the exit status (or -1 when it had to be killed / signalled).
  int stop(int sig, int timeout_ms = 10000);

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  int port_ = 0;
};

// Runs canopy-server with `args` to completion; returns its exit code (for bad-flag tests).
int run_server_to_exit(const std::vector<std::string>& args, std::string* stderr_text, int timeout_ms = 20000);

std::string server_path();  // CANOPY_SERVER_EXE

}  // namespace canopy::itest
