#include "ws_client.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>

namespace canopy::itest {

namespace {

using Clock = std::chrono::steady_clock;

int connect_loopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(std::uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return fd;
}

bool send_all(int fd, const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::send(fd, c, n, MSG_NOSIGNAL);
    if (w <= 0) return false;
    c += w;
    n -= std::size_t(w);
  }
  return true;
}

// Reads until `pred(buffer)` or timeout / EOF.
template <class Pred>
bool read_until(int fd, std::string& buf, int timeout_ms, Pred pred) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  char tmp[65536];
  while (!pred(buf)) {
    const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
    if (left <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, left) <= 0) return false;
    const ssize_t r = ::read(fd, tmp, sizeof tmp);
    if (r <= 0) return pred(buf);
    buf.append(tmp, std::size_t(r));
  }
  return true;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

int status_of(const std::string& head) {
  if (head.size() < 12 || head.compare(0, 5, "HTTP/") != 0) return 0;
  return std::atoi(head.c_str() + 9);
}

}  // namespace

bool HttpResponse::has_header(std::string_view h) const {
  return head.find("\r\n" + lower(std::string(h))) != std::string::npos;
}

HttpResponse http_request(int port, const std::string& method, const std::string& target, int timeout_ms) {
  HttpResponse r;
  const int fd = connect_loopback(port);
  if (fd < 0) return r;
  const std::string req = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  std::string buf;
  if (send_all(fd, req.data(), req.size())) {
    read_until(fd, buf, timeout_ms, [](const std::string& b) { return b.find("\r\n\r\n") != std::string::npos; });
    const std::size_t hend = buf.find("\r\n\r\n");
    if (hend != std::string::npos) {
      r.status = status_of(buf);
      r.head = lower(buf.substr(0, hend + 2));
      std::size_t want = std::string::npos;
      if (auto p = r.head.find("\r\ncontent-length:"); p != std::string::npos)
        want = std::size_t(std::atoll(r.head.c_str() + p + 17));
      read_until(fd, buf, timeout_ms, [&](const std::string& b) { return want != std::string::npos && b.size() >= hend + 4 + want; });
      r.body = buf.substr(hend + 4);
      if (want != std::string::npos && r.body.size() > want) r.body.resize(want);
    }
  }
  ::close(fd);
  return r;
}

WsClient::~WsClient() { close_socket(); }

void WsClient::close_socket() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

int WsClient::connect(int port, const std::string& target, const std::string& subprotocol, const std::string& origin) {
  close_socket();
  in_.clear();
  fd_ = connect_loopback(port);
  if (fd_ < 0) return 0;
  std::string req = "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                    "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";
  if (!subprotocol.empty()) req += "Sec-WebSocket-Protocol: " + subprotocol + "\r\n";
  if (!origin.empty()) req += "Origin: " + origin + "\r\n";
  req += "\r\n";
  if (!send_all(fd_, req.data(), req.size())) return 0;
  read_until(fd_, in_, 10000, [](const std::string& b) { return b.find("\r\n\r\n") != std::string::npos; });
  const std::size_t hend = in_.find("\r\n\r\n");
  if (hend == std::string::npos) return 0;
  const int status = status_of(in_);
  in_.erase(0, hend + 4);
  if (status != 101) close_socket();
  return status;
}

bool WsClient::send_frame(int opcode, std::string_view payload, bool fin) {
  if (fd_ < 0) return false;
  std::string f;
  f += char((fin ? 0x80 : 0) | (opcode & 0x0f));
  const std::size_t n = payload.size();
  if (n < 126) {
    f += char(0x80 | n);
  } else if (n < 65536) {
    f += char(0x80 | 126);
    f += char(n >> 8);
    f += char(n & 0xff);
  } else {
    f += char(0x80 | 127);
    for (int i = 7; i >= 0; --i) f += char((std::uint64_t(n) >> (8 * i)) & 0xff);
  }
  const unsigned char mask[4] = {0x12, 0x34, 0x56, 0x78};
  f.append(reinterpret_cast<const char*>(mask), 4);
  const std::size_t off = f.size();
  f.append(payload);
  for (std::size_t i = 0; i < n; ++i) f[off + i] = char(f[off + i] ^ char(mask[i % 4]));
  return send_all(fd_, f.data(), f.size());
}

bool WsClient::fill(int timeout_ms) {
  if (fd_ < 0) return false;
  pollfd p{fd_, POLLIN, 0};
  if (::poll(&p, 1, timeout_ms) <= 0) return false;
  char tmp[65536];
  const ssize_t r = ::recv(fd_, tmp, sizeof tmp, 0);
  if (r <= 0) {
    close_socket();
    return false;
  }
  in_.append(tmp, std::size_t(r));
  return true;
}

WsMessage WsClient::recv(int timeout_ms) {
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  WsMessage msg;
  std::string assembling;
  int assembling_op = 0;
  for (;;) {
    // Try to parse one frame from in_.
    if (in_.size() >= 2) {
      const auto b0 = std::uint8_t(in_[0]), b1 = std::uint8_t(in_[1]);
      std::size_t len = b1 & 0x7f, hdr = 2;
      if (len == 126 && in_.size() >= 4) {
        len = (std::size_t(std::uint8_t(in_[2])) << 8) | std::uint8_t(in_[3]);
        hdr = 4;
      } else if (len == 127 && in_.size() >= 10) {
        len = 0;
        for (int i = 0; i < 8; ++i) len = (len << 8) | std::uint8_t(in_[std::size_t(2 + i)]);
        hdr = 10;
      }
      const bool have_len = (b1 & 0x7f) < 126 || hdr > 2;
      if (have_len && in_.size() >= hdr + len) {
        std::string payload = in_.substr(hdr, len);
        in_.erase(0, hdr + len);
        const int op = b0 & 0x0f;
        const bool fin = (b0 & 0x80) != 0;
        if (op == 0x9) {  // ping -> pong
          send_frame(0xA, payload);
          continue;
        }
        if (op == 0xA) continue;
        if (op == 0x8) {
          msg.kind = WsMessage::close;
          msg.close_code = payload.size() >= 2 ? (std::uint8_t(payload[0]) << 8) | std::uint8_t(payload[1]) : 1005;
          msg.data = payload.size() > 2 ? payload.substr(2) : "";
          close_socket();
          return msg;
        }
        if (op != 0) assembling_op = op;
        assembling += payload;
        if (fin) {
          msg.kind = assembling_op == 0x2 ? WsMessage::binary : WsMessage::text;
          msg.data = std::move(assembling);
          return msg;
        }
        continue;
      }
    }
    const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
    if (left <= 0 || !fill(left)) return msg;  // none
  }
}

ServerProcess::~ServerProcess() { stop(SIGKILL, 5000); }

bool ServerProcess::start(const std::vector<std::string>& args, int timeout_ms) {
  int pipefd[2];
  if (::pipe2(pipefd, O_CLOEXEC) != 0) return false;
  std::vector<std::string> all = {server_path(), "--port", "0", "--host", "127.0.0.1"};
  all.insert(all.end(), args.begin(), args.end());
  pid_ = ::fork();
  if (pid_ == 0) {
    ::dup2(pipefd[1], STDOUT_FILENO);
    if (!log_path.empty()) {
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
      if (fd >= 0) ::dup2(fd, STDERR_FILENO);
    }
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(pipefd[1]);
  out_fd_ = pipefd[0];
  if (pid_ < 0) return false;
  std::string out;
  const std::string key = "serving http://127.0.0.1:";
  read_until(out_fd_, out, timeout_ms, [&](const std::string& b) {
    const auto p = b.find(key);
    return p != std::string::npos && b.find('/', p + key.size()) != std::string::npos;
  });
  const auto p = out.find(key);
  if (p == std::string::npos) return false;
  port_ = std::atoi(out.c_str() + p + key.size());
  return port_ > 0;
}

int ServerProcess::stop(int sig, int timeout_ms) {
  if (pid_ <= 0) return -1;
  ::kill(pid_, sig);
  int status = 0;
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (::waitpid(pid_, &status, WNOHANG) == 0) {
    if (Clock::now() > end) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &status, 0);
      pid_ = -1;
      return -1;
    }
    ::usleep(10000);
  }
  pid_ = -1;
  if (out_fd_ >= 0) ::close(out_fd_);
  out_fd_ = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

int run_server_to_exit(const std::vector<std::string>& args, std::string* stderr_text, int timeout_ms) {
  int errp[2];
  if (::pipe2(errp, O_CLOEXEC) != 0) return -1;
  std::vector<std::string> all = {server_path()};
  all.insert(all.end(), args.begin(), args.end());
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(errp[1], STDERR_FILENO);
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) ::dup2(devnull, STDOUT_FILENO);
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(errp[1]);
  std::string err;
  read_until(errp[0], err, timeout_ms, [](const std::string&) { return false; });
  ::close(errp[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (stderr_text) *stderr_text = err;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string server_path() { return CANOPY_SERVER_EXE; }

}  // namespace canopy::itest
