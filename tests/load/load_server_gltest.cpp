// Integration: canopy-server on a free loopback port (--port 0, it prints the port), canopy-load with 4 clients for 5 s.
// Every client must get frames, see no errors, and the report must be well-formed.
// Skips when canopy-server is not built in this build tree.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;

bool port_open(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const bool ok = fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  if (fd >= 0) close(fd);
  return ok;
}

// Starts argv[0] with stdout+stderr appended to `log`; returns the pid or -1.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string out;
  char buf[4096];
  while (in.read(buf, sizeof(buf)) || in.gcount() > 0) out.append(buf, static_cast<std::size_t>(in.gcount()));
  return out;
}

class Server {
 public:
  // --port 0: the server binds any free loopback port and prints it ("... ws://HOST:PORT/ws").
  explicit Server(const std::string& log) : log_(log) {
    pid_ = spawn({CANOPY_SERVER_BIN, "--host", "127.0.0.1", "--port", "0"}, log);
  }
  ~Server() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    int status = 0;
    for (int i = 0; i < 100 && waitpid(pid_, &status, WNOHANG) == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (waitpid(pid_, &status, WNOHANG) == 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
    }
  }
  bool alive() const {
    int status = 0;
    return pid_ > 0 && waitpid(pid_, &status, WNOHANG) == 0;
  }
  // Up to 90 s (the server generates its forest before it listens): the port it printed, once
  // it accepts connections; 0 on failure.
  int wait_ready() const {
    static const std::regex kServing(R"(ws://[0-9.]+:([0-9]+)/ws)");
    for (int i = 0; i < 900; ++i) {
      if (!alive()) return 0;
      std::smatch m;
      const std::string log = slurp(log_);
      if (std::regex_search(log, m, kServing)) {
        const int port = std::stoi(m[1].str());
        if (port > 0 && port_open(port)) return port;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return 0;
  }

 private:
  pid_t pid_ = -1;
  std::string log_;
};

int run_load(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = spawn(args, log);
  if (pid <= 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

TEST(LoadServer, FourClientsFiveSecondsAllGetFramesNoErrors) {
  if (!fs::exists(CANOPY_SERVER_BIN)) GTEST_SKIP() << "canopy-server not built: " << CANOPY_SERVER_BIN;
  const fs::path dir = fs::temp_directory_path() / ("canopy-load-it-" + std::to_string(getpid()));
  fs::create_directories(dir);
  Server server((dir / "server.log").string());
  const int port = server.wait_ready();
  ASSERT_GT(port, 0) << "server did not come up\n" << slurp((dir / "server.log").string());

  const std::string report = (dir / "report.json").string();
  const int rc = run_load({CANOPY_LOAD_BIN, "--url", "ws://127.0.0.1:" + std::to_string(port) + "/ws",
                           "--clients", "4", "--duration", "5", "--width", "320", "--height", "240",
                           "--fps", "5", "--verify", "--quiet", "--report", report},
                          (dir / "load.log").string());
  const std::string load_log = slurp((dir / "load.log").string());
  EXPECT_EQ(rc, 0) << load_log;
  EXPECT_TRUE(server.alive()) << slurp((dir / "server.log").string());

  const nlohmann::json j = nlohmann::json::parse(slurp(report), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << "report is not JSON\n" << load_log;
  EXPECT_EQ(j.at("tool"), "canopy-load");
  EXPECT_TRUE(j.at("ok").get<bool>()) << load_log;
  ASSERT_EQ(j.at("steps").size(), 1u);
  const nlohmann::json& step = j["steps"][0];
  EXPECT_EQ(step.at("clients"), 4);
  ASSERT_EQ(step.at("per_client").size(), 4u);
  for (const nlohmann::json& c : step["per_client"]) {
    SCOPED_TRACE("client " + c.at("id").dump());
    EXPECT_GT(c.at("frames").get<int>(), 0);
    EXPECT_EQ(c.at("error_count").get<int>(), 0) << c.at("errors").dump() << " " << c.at("last_error");
    EXPECT_EQ(c.at("verified"), c.at("frames"));
    EXPECT_GT(c.at("latency_ms").at("count").get<int>(), 0);
    EXPECT_GE(c["latency_ms"].at("p95").get<double>(), c["latency_ms"].at("p50").get<double>());
    EXPECT_GT(c.at("cameras_sent").get<int>(), 0);
  }
  if (!step.at("host").is_null()) {  // Linux: this machine's CPU over the step, shares sum to 1
    const nlohmann::json& h = step["host"];
    EXPECT_NEAR(h.at("own_cpu_fraction").get<double>() + h.at("other_cpu_fraction").get<double>() +
                    h.at("idle_fraction").get<double>() + h.at("steal_fraction").get<double>(),
                1.0, 1e-6);
    EXPECT_GT(h["other_cpu_fraction"].get<double>(), 0.0) << "the server rendered on this machine";
  }
  const nlohmann::json& t = step.at("totals");
  EXPECT_GT(t.at("fps").get<double>(), 0.0);
  EXPECT_EQ(t.at("clients_with_frames"), 4);
  EXPECT_EQ(t.at("errors"), 0);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
