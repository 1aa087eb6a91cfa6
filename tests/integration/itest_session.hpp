// Shared helpers of the canopy-server integration tests: a small scene file, and a blocking
// session client on top of WsClient that acks every frame and keeps the text messages it read.
// Single-threaded: one SessionClient per thread. Uses gtest EXPECTs for malformed server output.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "codec/jpeg.hpp"
#include "protocol/protocol.hpp"
#include "ws_client.hpp"

namespace canopy::itest {

namespace proto = canopy::protocol;
using Clock = std::chrono::steady_clock;

// This process's scratch folder, made on first use and removed when the process exits (ctest
// runs every test in a process of its own, so each would otherwise leave one behind).
inline std::string temp_dir() {
  static const std::filesystem::path* const dir = [] {
    // Never destroyed, so the exit handler can still read it after static destructors ran.
    auto* d = new std::filesystem::path(std::filesystem::temp_directory_path() /
                                        ("canopy-itest-" + std::to_string(::getpid())));
    std::filesystem::create_directories(*d);
    std::atexit([] {
      std::error_code ec;  // best effort: a folder left behind is no reason to fail the test
      std::filesystem::remove_all(*dir, ec);
    });
    return d;
  }();
  return dir->string();
}

inline std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = temp_dir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

inline std::string tiny_scene() {
  return write_file("tiny-scene.json", R"({"seed": 3,
    "terrain": {"size": [40, 40], "relief": 2, "seed": 5, "draw": true},
    "species": [{"name": "oak", "preset": "broadleaf", "seed": 7, "count": 10, "detail": 0.3},
                {"name": "fir", "preset": "conifer", "seed": 9, "count": 6, "detail": 0.3}],
    "impostors": {"cache_mb": 8},
    "camera": {"spawn": {"pos": [0, 6, 30], "yaw": 0, "pitch": -5, "fov": 60}}})");
}

// Everything a test reads from one session: the frames (acked as they come) and text messages.
struct Frame {
  proto::FrameHeader h;
  int jpeg_w = 0, jpeg_h = 0;
  std::vector<std::uint8_t> jpeg;  // the payload, for tests that decode it
};

struct Session {  // one viewer connection
  WsClient ws;
  std::vector<proto::ServerMessage> texts;
  std::deque<Frame> frames;  // received while waiting for a text message
  std::optional<int> close_code;

  // Reads until `pred` holds for a frame (returns it) or timeout. Every frame is acked.
  std::optional<Frame> frame_where(const std::function<bool(const Frame&)>& pred,
                                   int timeout_ms = 20000, bool use_queue = true) {
    const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
    codec::JpegDecoder dec;
    while (use_queue && !frames.empty()) {
      Frame f = frames.front();
      frames.pop_front();
      if (pred(f)) return f;
    }
    while (Clock::now() < end) {
      const int left =
          int(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
      WsMessage m = ws.recv(std::max(1, left));
      if (m.kind == WsMessage::close) close_code = m.close_code;
      if (m.kind == WsMessage::none || m.kind == WsMessage::close) return std::nullopt;
      if (m.kind == WsMessage::text) {
        auto r = proto::parse_server_message(m.data);
        EXPECT_TRUE(r.ok()) << m.data;
        if (r.ok()) texts.push_back(r.value());
        continue;
      }
      const auto* p = reinterpret_cast<const std::uint8_t*>(m.data.data());
      auto d = proto::decode_frame_header(p, m.data.size());
      EXPECT_TRUE(std::holds_alternative<proto::DecodedHeader>(d));
      if (!std::holds_alternative<proto::DecodedHeader>(d)) continue;
      const auto& dh = std::get<proto::DecodedHeader>(d);
      Frame f;
      f.h = dh.header;
      f.jpeg.assign(p + dh.payload_offset, p + dh.payload_offset + dh.payload_size);
      EXPECT_TRUE(dec.header({p + dh.payload_offset, dh.payload_size}, f.jpeg_w, f.jpeg_h))
          << dec.error();
      ws.send_text(proto::serialize(proto::ClientMessage{proto::Ack{f.h.frame_id}}));
      if (pred(f)) return f;
    }
    return std::nullopt;
  }
  std::optional<Frame> any_frame(int timeout_ms = 20000) {
    return frame_where([](const Frame&) { return true; }, timeout_ms);
  }
  // Reads until a text message of type T (frames acked meanwhile).
  template <class T>
  std::optional<T> text_of(int timeout_ms = 10000,
                           const std::function<bool(const T&)>& pred = nullptr) {
    const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
    std::size_t seen = 0;
    while (Clock::now() < end) {
      for (; seen < texts.size(); ++seen)
        if (auto* t = std::get_if<T>(&texts[seen]); t && (!pred || pred(*t))) {
          T out = *t;
          texts.erase(texts.begin() + std::ptrdiff_t(seen));
          return out;
        }
      const int left =
          int(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
      if (auto f = frame_where([](const Frame&) { return true; }, std::min(left, 200), false))
        frames.push_back(*f);
      if (!ws.open()) {
        for (; seen < texts.size(); ++seen)
          if (auto* t = std::get_if<T>(&texts[seen]); t && (!pred || pred(*t))) return *t;
        return std::nullopt;
      }
    }
    return std::nullopt;
  }
  bool send(const proto::ClientMessage& m) { return ws.send_text(proto::serialize(m)); }
  std::optional<proto::Welcome> hello(int port, int w = 320, int h = 240,
                                      const std::string& token = "",
                                      const std::string& target = "/ws") {
    if (ws.connect(port, target) != 101) return std::nullopt;
    proto::Hello hl;
    hl.width = w;
    hl.height = h;
    hl.token = token;
    hl.client = "server_gltest";
    send(hl);
    return text_of<proto::Welcome>(20000);
  }
  // Waits until the connection closes; returns the close code.
  std::optional<int> wait_close(int timeout_ms = 10000) {
    const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (Clock::now() < end && !close_code && ws.open())
      frame_where([](const Frame&) { return false; }, 200);
    return close_code;
  }
};

// A Prometheus counter or gauge in a /metrics body (-1 when absent).
inline double metric_value(const std::string& body, const std::string& name) {
  for (std::size_t at = 0; (at = body.find(name + " ", at)) != std::string::npos;
       at += name.size()) {
    if (at == 0 || body[at - 1] == '\n') return std::stod(body.substr(at + name.size() + 1));
  }
  return -1.0;
}

inline proto::Camera camera(std::uint32_t seq, double z, double yaw = 0) {
  proto::Camera c;
  c.seq = seq;
  c.pose.pos = {0.0, 6.0, z};
  c.pose.yaw = yaw;
  c.pose.pitch = -5;
  c.pose.fov = 60;
  return c;
}

}  // namespace canopy::itest
