// canopy-server: the streaming render service (DESIGN.md "Executables", protocol/SPEC.md).
// main() parses flags and the config file, loads the scene (the embedded default forest when
// --scene is absent), starts stream::Server and runs its lws service loop on this thread until
// SIGTERM/SIGINT. Threads: see server/stream/server.hpp and render_loop.hpp.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "app/cli.hpp"
#include "default_scene.hpp"
#include "engine/forest.hpp"
#include "impostor/config.hpp"
#include "stream/config.hpp"
#include "stream/server.hpp"

namespace {

using namespace canopy;

constexpr const char* kUsage =
    R"(usage: canopy-server [--scene FILE] [--port 8080] [--host 127.0.0.1] [--config FILE.json] [options]

Serves the forest over WebSocket (ws://HOST:PORT/ws, subprotocol canopy.v1), the web viewer at
GET /, GET /healthz (JSON) and GET /metrics (Prometheus text). Flags override --config keys.
  --scene FILE            scene file (default: the built-in default forest)
  --port N                TCP port (default 8080; 0 = any free port, printed on start)
  --host ADDR             listen address (default 127.0.0.1)
  --config FILE.json      JSON config (keys: see server/config/canopy-server.example.json)
  --max-sessions N        concurrent viewers (default 8); more get close 1013
  --target-fps F          default frames per second per session (default 30)
  --width W --height H    default frame size (hello sets its own)
  --max-width W --max-height H   largest frame accepted (default 1920x1200)
  --min-target-fps F --max-target-fps F   accepted target_fps range (default 1..60)
  --quality Q             JPEG quality of still/refined frames (default 80)
  --moving-quality Q      JPEG quality while the camera moves (default 60)
  --min-quality Q --max-quality Q         accepted quality range (default 10..95)
  --allowed-origins LIST  comma-separated Origin values allowed to connect (default: any)
  --token-file FILE       access token required (URL ?token= or hello.token); also env CANOPY_TOKEN
  --web-root DIR          viewer files (default: client-web/ next to the build)
  --encoder-threads N     JPEG encoder threads (default 2)
  --render-threads N      GL contexts, each rendering its share of the sessions with its own
                          impostor cache of impostors.cache_mb (default 1; 2 serves several
                          viewers faster on a CPU-only machine)
  --max-camera-rate N     camera messages per second per session (default 240)
  --idle-timeout S        close (1008) a session that sent no message for S seconds (default 120)
  --half-open S           drop a connection silent for S seconds, PING sent at S/2 (default 40)
  --gl auto|device|surfaceless   EGL platform (default auto)
  --help                  this text
Exit codes: 0 ok (also after SIGTERM/SIGINT), 1 runtime failure, 2 bad usage, 3 file error.)";

bool read_file(const std::string& path, std::string& out) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return false;
  std::ostringstream ss;
  ss << f.rdbuf();
  out = ss.str();
  return bool(f) || f.eof();
}

std::string exe_dir() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : p.parent_path().string();
}

// First existing candidate: <exe>/../../NAME (the build/bin layout), then the source tree.
std::string locate(const std::string& name) {
  const std::filesystem::path a = std::filesystem::path(exe_dir()) / ".." / ".." / name;
  std::error_code ec;
  if (std::filesystem::is_directory(a, ec)) return std::filesystem::weakly_canonical(a, ec).string();
  return std::string(CANOPY_SOURCE_DIR) + "/" + name;
}

int usage_error(const std::string& msg) {
  std::fprintf(stderr, "canopy-server: %s\n", msg.c_str());
  return app::kExitUsage;
}

// Returns 0 to go on, -1 after --help, or an exit code.
int parse(int argc, char** argv, stream::ServerConfig& c) {
  app::Args a({"scene",
               "port",
               "host",
               "config",
               "max-sessions",
               "target-fps",
               "width",
               "height",
               "max-width",
               "max-height",
               "min-target-fps",
               "max-target-fps",
               "quality",
               "moving-quality",
               "min-quality",
               "max-quality",
               "allowed-origins",
               "token-file",
               "web-root",
               "encoder-threads",
               "render-threads",
               "max-camera-rate",
               "idle-timeout",
               "half-open",
               "gl"},
              {"help"});
  if (!a.parse(argc, argv)) return usage_error(a.error());
  if (a.has("help")) return std::puts(kUsage), -1;
  std::string err;
  if (a.has("config")) {
    std::string text;
    if (!read_file(a.str("config", ""), text))
      return std::fprintf(stderr, "canopy-server: cannot read --config %s\n", a.str("config", "").c_str()), app::kExitIo;
    if (stream::load_config_json(text, c, err) != stream::ConfigError::none) return usage_error(err);
  }
  if (const char* t = std::getenv("CANOPY_TOKEN"); t && *t) c.token = t;
  if (a.has("token-file")) {
    std::string t;
    if (!read_file(a.str("token-file", ""), t))
      return std::fprintf(stderr, "canopy-server: cannot read --token-file\n"), app::kExitIo;
    while (!t.empty() && (t.back() == '\n' || t.back() == '\r' || t.back() == ' ')) t.pop_back();
    c.token = t;
  }
  c.scene = a.str("scene", c.scene);
  c.host = a.str("host", c.host);
  c.web_root = a.str("web-root", c.web_root);
  c.gl = a.str("gl", c.gl);
  if (a.has("allowed-origins")) c.allowed_origins = stream::split_list(a.str("allowed-origins", ""));
  struct IntFlag { const char* name; int* field; long long lo, hi; };
  const IntFlag ints[] = {{"port", &c.port, 0, 65535},
                          {"max-sessions", &c.max_sessions, 1, 1024},
                          {"width", &c.width, 16, 4096},
                          {"height", &c.height, 16, 4096},
                          {"max-width", &c.max_width, 16, 4096},
                          {"max-height", &c.max_height, 16, 4096},
                          {"quality", &c.quality, 1, 100},
                          {"moving-quality", &c.moving_quality, 1, 100},
                          {"min-quality", &c.min_quality, 1, 100},
                          {"max-quality", &c.max_quality, 1, 100},
                          {"encoder-threads", &c.encoder_threads, 1, 16},
                          {"render-threads", &c.render_threads, 1, 8},
                          {"max-camera-rate", &c.max_camera_rate, 1, 10000},
                          {"half-open", &c.half_open_s, 2, 3600}};
  for (const IntFlag& f : ints) {
    long long v = *f.field;
    if (!a.integer(f.name, f.lo, f.hi, v)) return usage_error(a.error());
    *f.field = int(v);
  }
  if (!a.number("target-fps", 1, 240, c.target_fps) || !a.number("min-target-fps", 1, 240, c.min_target_fps) ||
      !a.number("max-target-fps", 1, 240, c.max_target_fps) ||
      !a.number("idle-timeout", 1, 86400, c.idle_timeout_s))
    return usage_error(a.error());
  if (stream::validate(c, err) != stream::ConfigError::none) return usage_error(err);
  return 0;
}

void on_signal(int) { stream::Server::request_stop(); }

void install_signals() {
  std::signal(SIGPIPE, SIG_IGN);
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  app::keep_large_allocations();
  stream::ServerConfig cfg;
  const int rc = parse(argc, argv, cfg);
  if (rc != 0) return rc < 0 ? 0 : rc;
  install_signals();

  std::string err;
  const std::string scene_name = cfg.scene.empty() ? "built-in default forest" : cfg.scene;
  auto forest = cfg.scene.empty() ? engine::Forest::from_text(app::kDefaultSceneJson, err)
                                  : engine::Forest::load(cfg.scene, err);
  if (!forest) return std::fprintf(stderr, "canopy-server: %s: %s\n", scene_name.c_str(), err.c_str()), app::kExitIo;
  impostor::Config icfg;
  if (forest->spec().impostors.is_object() &&
      impostor::load_config(forest->spec().impostors, icfg, err) != impostor::ConfigError::none)
    return std::fprintf(stderr, "canopy-server: %s: impostors: %s\n", scene_name.c_str(), err.c_str()), app::kExitUsage;

  stream::ServerPaths paths;
  paths.web_root = cfg.web_root.empty() ? locate("client-web") : cfg.web_root;
  paths.protocol_dir = locate("protocol");
  stream::Server server(cfg, *forest, icfg, paths);
  if (!server.start(err)) return std::fprintf(stderr, "canopy-server: %s\n", err.c_str()), app::kExitFailure;
  const std::string threads =
      cfg.render_threads > 1 ? ", " + std::to_string(cfg.render_threads) + " render threads" : "";
  std::fprintf(stderr, "canopy-server: %s, %zu trees; GL: %s%s\n", scene_name.c_str(),
               forest->instances().size(), server.gl_renderer().c_str(), threads.c_str());
  std::printf("canopy-server: serving http://%s:%d/ (WebSocket ws://%s:%d/ws)\n", cfg.host.c_str(), server.port(),
              cfg.host.c_str(), server.port());
  std::fflush(stdout);
  const int code = server.run();
  std::fprintf(stderr, "canopy-server: stopped\n");
  return code;
}
