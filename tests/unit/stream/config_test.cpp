// ServerConfig from JSON and its validation.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "stream/config.hpp"

namespace {

using namespace canopy::stream;

TEST(ServerConfig, DefaultsAreValid) {
  ServerConfig c;
  std::string err;
  EXPECT_EQ(validate(c, err), ConfigError::none) << err;
  const auto l = limits_of(c);
  EXPECT_EQ(l.max_width, 1920);
  EXPECT_EQ(l.max_frames_in_flight, 2u);
  EXPECT_EQ(l.max_message_bytes, 65536u);
}

TEST(ServerConfig, JsonKeysApply) {
  ServerConfig c;
  std::string err;
  ASSERT_EQ(
      load_config_json(R"({"port": 9000, "host": "0.0.0.0", "max_sessions": 3, "target_fps": 20,
      "allowed_origins": ["https://a.example", "https://b.example"], "token": "t0k", "max_width": 1024,
      "quality": 85, "moving_quality": 55, "gl": "surfaceless", "still_ms": 120,
      "idle_timeout_s": 30, "half_open_s": 10, "render_threads": 2})",
                       c, err),
      ConfigError::none)
      << err;
  EXPECT_EQ(c.port, 9000);
  EXPECT_EQ(c.host, "0.0.0.0");
  EXPECT_EQ(c.max_sessions, 3);
  EXPECT_DOUBLE_EQ(c.target_fps, 20);
  ASSERT_EQ(c.allowed_origins.size(), 2u);
  EXPECT_EQ(c.allowed_origins[1], "https://b.example");
  EXPECT_EQ(c.token, "t0k");
  EXPECT_EQ(c.max_width, 1024);
  EXPECT_EQ(c.gl, "surfaceless");
  EXPECT_DOUBLE_EQ(c.idle_timeout_s, 30);
  EXPECT_EQ(c.half_open_s, 10);
  EXPECT_EQ(c.render_threads, 2);
  EXPECT_EQ(validate(c, err), ConfigError::none) << err;
  EXPECT_EQ(limits_of(c).max_width, 1024);
}

TEST(ServerConfig, BadJsonAndKeysAreNamedErrors) {
  ServerConfig c;
  std::string err;
  EXPECT_EQ(load_config_json("{", c, err), ConfigError::bad_json);
  EXPECT_EQ(load_config_json("[1]", c, err), ConfigError::bad_json);
  EXPECT_EQ(load_config_json(R"({"colour": 1})", c, err), ConfigError::unknown_key);
  EXPECT_NE(err.find("colour"), std::string::npos);
  EXPECT_EQ(load_config_json(R"({"port": "80"})", c, err), ConfigError::bad_type);
  EXPECT_EQ(load_config_json(R"({"port": 80.5})", c, err), ConfigError::bad_type);
  EXPECT_EQ(load_config_json(R"({"allowed_origins": "x"})", c, err), ConfigError::bad_type);
  EXPECT_EQ(load_config_json(R"({"allowed_origins": [1]})", c, err), ConfigError::bad_type);
}

TEST(ServerConfig, ValidationCatchesRangesAndInconsistency) {
  std::string err;
  auto check = [&](auto edit, ConfigError want) {
    ServerConfig c;
    edit(c);
    EXPECT_EQ(validate(c, err), want) << err;
  };
  check([](ServerConfig& c) { c.port = 70000; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.max_sessions = 0; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.max_width = 5000; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.min_width = 900, c.max_width = 800; }, ConfigError::inconsistent);
  check([](ServerConfig& c) { c.width = 4000; }, ConfigError::inconsistent);
  check([](ServerConfig& c) { c.target_fps = 100; }, ConfigError::inconsistent);
  check([](ServerConfig& c) { c.quality = 99; }, ConfigError::inconsistent);
  check([](ServerConfig& c) { c.min_quality = 90, c.max_quality = 20; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.gl = "vulkan"; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.token = std::string(2000, 'x'); }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.encoder_threads = 0; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.render_threads = 0; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.render_threads = 9; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.idle_timeout_s = 0; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.idle_timeout_s = std::nan(""); }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.half_open_s = 1; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.latch_wait_ms = 0; }, ConfigError::none);  // never wait
  check([](ServerConfig& c) { c.latch_wait_ms = -1; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.latch_wait_ms = 51; }, ConfigError::out_of_range);
  check([](ServerConfig& c) { c.latch_wait_ms = std::nan(""); }, ConfigError::out_of_range);
}

TEST(ServerConfig, LatchWaitKey) {
  ServerConfig c;
  EXPECT_DOUBLE_EQ(c.latch_wait_ms, 8.0);
  std::string err;
  ASSERT_EQ(load_config_json(R"({"latch_wait_ms": 2.5})", c, err), ConfigError::none) << err;
  EXPECT_DOUBLE_EQ(c.latch_wait_ms, 2.5);
  EXPECT_EQ(load_config_json(R"({"latch_wait_ms": "2"})", c, err), ConfigError::bad_type);
  c.latch_wait_ms = 60;
  EXPECT_EQ(validate(c, err), ConfigError::out_of_range);
  EXPECT_NE(err.find("latch_wait_ms"), std::string::npos) << err;
}

TEST(ServerConfig, TokenNeverAppearsInErrors) {
  ServerConfig c;
  c.token = std::string(1500, 'S');
  std::string err;
  EXPECT_NE(validate(c, err), ConfigError::none);
  EXPECT_EQ(err.find("SSSS"), std::string::npos);
}

TEST(ServerConfig, SplitList) {
  EXPECT_EQ(split_list("a, b,,c"), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(split_list("").empty());
}

}  // namespace

namespace {
TEST(ServerConfig, ShippedExampleLoadsAndValidates) {
  std::ifstream f("server/config/canopy-server.example.json");  // tests run from the source root
  ASSERT_TRUE(f) << "server/config/canopy-server.example.json";
  std::stringstream ss;
  ss << f.rdbuf();
  canopy::stream::ServerConfig c;
  std::string err;
  ASSERT_EQ(canopy::stream::load_config_json(ss.str(), c, err), canopy::stream::ConfigError::none) << err;
  EXPECT_EQ(canopy::stream::validate(c, err), canopy::stream::ConfigError::none) << err;
  EXPECT_EQ(c.port, 8080);
}
}  // namespace
