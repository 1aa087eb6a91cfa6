// canopy::stream::Server — canopy-server's network side: one libwebsockets port serving the
// viewer files (GET /), /healthz, /metrics and the WebSocket /ws (subprotocol canopy.v1).
//
// PURPOSE
//   Speaks protocol v1 (protocol/SPEC.md) with every viewer: validates each message, applies
//   the error budget and rate limits, checks origin / token / capacity, and streams the frames
//   the RenderLoop produces under the Pacer's flow control.
// THREADS AND OWNERSHIP (libwebsockets minimal-ws-server-threads pattern)
//   - lws service thread = the thread that calls run(): owns the lws context, every wsi and
//     per-connection state (Connection), writes ONLY in LWS_CALLBACK_SERVER_WRITEABLE, one
//     lws_write per callback. Other threads never call lws APIs except lws_cancel_service().
//   - render thread + encoder threads: see render_loop.hpp. They reach the service thread
//     through Hub::post_writable() -> lws_cancel_service() -> LWS_CALLBACK_EVENT_WAIT_CANCELLED.
//   - request_stop() may be called from a signal handler (it sets a flag and cancels the wait).
// USAGE
//   Server server(cfg, *forest, impostor_cfg, {.web_root = ..., .protocol_dir = ...});
//   if (!server.start(err)) die(err);   // GL ready, port bound
//   printf("http://%s:%d/\n", host, server.port());
//   return server.run();                // until SIGTERM/SIGINT: bye + close 1001 to all, 0
// DOES NOT
//   Render or encode (RenderLoop does), parse command lines (app/server_main.cpp does).
#pragma once

#include <memory>
#include <string>

#include "engine/forest.hpp"
#include "impostor/config.hpp"
#include "stream/config.hpp"

namespace canopy::stream {

struct ServerPaths {
  std::string web_root;      // client-web/ folder (may not exist: a placeholder page is served)
  std::string protocol_dir;  // protocol/ folder: /protocol/canopy-protocol.mjs comes from here
};

class Server {
 public:
  Server(const ServerConfig& cfg, const engine::Forest& forest, const impostor::Config& impostor_cfg,
         const ServerPaths& paths);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  bool start(std::string& error);
  int port() const;
  std::string gl_renderer() const;
  int run();

  static void request_stop();  // async-signal-safe

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace canopy::stream
