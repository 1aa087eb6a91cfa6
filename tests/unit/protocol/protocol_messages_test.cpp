// Messages: serialize/parse round trips, session rules, limits, policy, constants, robustness.
#include "protocol/protocol.hpp"

#include "vectors.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <random>

namespace canopy::protocol {
namespace {

using nlohmann::json;

TEST(ClientMessages, SerializeParseRoundTrip) {
  Camera c;
  c.seq = 42;
  c.t_ms = 1234.5;
  c.pose = CameraPose{{1.5, 2, -3}, 45, -10, 70};
  auto r = parse_client_message(serialize(c));
  ASSERT_TRUE(r.ok()) << r.error().message;
  const auto& back = std::get<Camera>(r.value());
  EXPECT_EQ(back.seq, 42u);
  EXPECT_EQ(back.t_ms, 1234.5);
  EXPECT_EQ(back.pose.pos, (Vec3{1.5, 2, -3}));
  EXPECT_EQ(back.pose.yaw, 45);
  EXPECT_EQ(back.pose.pitch, -10);
  EXPECT_EQ(back.pose.fov, 70);

  Settings s;
  s.mode = Mode::true_geometry;
  s.quality = 55;
  auto rs = parse_client_message(serialize(s));
  ASSERT_TRUE(rs.ok());
  const auto& sb = std::get<Settings>(rs.value());
  EXPECT_EQ(sb.mode, Mode::true_geometry);
  EXPECT_EQ(sb.quality, 55);
  EXPECT_FALSE(sb.target_fps.has_value());
  EXPECT_EQ(json::parse(serialize(s)).at("mode"), "true");
}

TEST(ClientMessages, HelloTokenOmittedWhenEmpty) {
  Hello h;
  h.width = 640;
  h.height = 480;
  EXPECT_FALSE(json::parse(serialize(h)).contains("token"));
  h.token = "t0k";
  auto r = parse_client_message(serialize(h));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::get<Hello>(r.value()).token, "t0k");
}

TEST(ClientMessages, YawIsNormalisedIntoHalfOpenRange) {
  for (double y : {-1e12, -725.25, -360.0, -180.0, 0.0, 179.9, 180.0, 359.0, 1080.5, 1e15}) {
    double n = normalize_yaw(y);
    EXPECT_GE(n, -180.0) << y;
    EXPECT_LT(n, 180.0) << y;
  }
  EXPECT_EQ(normalize_yaw(270), -90);
  EXPECT_EQ(normalize_yaw(-190), 170);
}

TEST(ClientMessages, InvalidUtf8IsBadJson) {
  std::string raw = R"({"type":"hello","version":1,"width":800,"height":600,"token":"\xff\xfe"})";
  auto r = parse_client_message(raw);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::bad_json);
}

TEST(ClientMessages, EmbeddedNulIsBadJson) {
  std::string raw("{\"type\":\"ping\"}\0junk", 20);
  auto r = parse_client_message(raw);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::bad_json);
}

TEST(Session, HelloFirstAndOnlyOnce) {
  EXPECT_EQ(check_sequence(false, Camera{}), ErrorCode::hello_required);
  EXPECT_EQ(check_sequence(false, Hello{}), std::nullopt);
  EXPECT_EQ(check_sequence(true, Hello{}), ErrorCode::duplicate_hello);
  EXPECT_EQ(check_sequence(true, Ack{}), std::nullopt);
}

TEST(Session, ServerLimitsNarrowTheProtocolRanges) {
  Limits l;
  l.max_width = 1920;
  l.max_height = 1080;
  l.max_target_fps = 60;
  Hello h;
  h.width = 2560;
  h.height = 1440;
  auto e = check_limits(h, l);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, ErrorCode::out_of_range);
  EXPECT_EQ(e->field, "width");
  h.width = 1920;
  h.height = 1080;
  EXPECT_FALSE(check_limits(h, l).has_value());
  Settings s;
  s.target_fps = 120;
  ASSERT_TRUE(check_limits(s, l).has_value());
  EXPECT_EQ(check_limits(s, l)->field, "target_fps");
  s.target_fps = 60;
  EXPECT_FALSE(check_limits(s, l).has_value());
}

TEST(Errors, NamesRoundTripAndMatchConstantsJson) {
  const json k = [] {
    std::ifstream in(std::string(CANOPY_PROTOCOL_VECTORS) + "/constants.json");
    return json::parse(in);
  }();
  ASSERT_EQ(k.at("error_codes").size(), static_cast<std::size_t>(kErrorCodeCount));
  for (int i = 0; i < kErrorCodeCount; ++i) {
    auto code = static_cast<ErrorCode>(i);
    EXPECT_EQ(to_string(code), k.at("error_codes")[static_cast<std::size_t>(i)].get<std::string>());
    EXPECT_EQ(error_code_from_string(to_string(code)), code);
    const json& p = k.at("error_policy").at(std::string(to_string(code)));
    EXPECT_EQ(error_policy(code).fatal, p.at("fatal").get<bool>()) << to_string(code);
    EXPECT_EQ(static_cast<int>(error_policy(code).close), p.at("close").get<int>())
        << to_string(code);
  }
  EXPECT_FALSE(error_code_from_string("no_such_code").has_value());
  for (std::size_t i = 0; i < k.at("header_errors").size(); ++i) {
    EXPECT_EQ(to_string(static_cast<HeaderError>(i)), k.at("header_errors")[i].get<std::string>());
  }
  const json& L = k.at("limits");
  EXPECT_EQ(k.at("version"), kVersion);
  EXPECT_EQ(k.at("subprotocol"), std::string(kSubprotocol));
  EXPECT_EQ(k.at("frame_header_size"), kFrameHeaderSize);
  EXPECT_EQ(L.at("maxTextBytes"), kMaxTextBytes);
  EXPECT_EQ(L.at("maxDepth"), kMaxDepth);
  EXPECT_EQ(L.at("minSize"), kMinSize);
  EXPECT_EQ(L.at("maxSize"), kMaxSize);
  EXPECT_EQ(L.at("minFov"), kMinFov);
  EXPECT_EQ(L.at("maxFov"), kMaxFov);
  EXPECT_EQ(L.at("maxPitch"), kMaxPitch);
  EXPECT_EQ(L.at("maxCoord"), kMaxCoord);
  EXPECT_EQ(L.at("minTargetFps"), kMinTargetFps);
  EXPECT_EQ(L.at("maxTargetFps"), kMaxTargetFps);
  EXPECT_EQ(L.at("minQuality"), kMinQuality);
  EXPECT_EQ(L.at("maxQuality"), kMaxQuality);
  EXPECT_EQ(L.at("maxTokenBytes"), kMaxTokenBytes);
  EXPECT_EQ(L.at("maxShortStringBytes"), kMaxShortStringBytes);
  EXPECT_EQ(L.at("maxJsonInteger"), kMaxJsonInteger);
  EXPECT_EQ(L.at("errorBudget"), kErrorBudget);
  EXPECT_EQ(L.at("errorWindowSeconds"), kErrorWindowSeconds);
  const json& cc = k.at("close_codes");
  EXPECT_EQ(cc.at("going_away"), static_cast<int>(CloseCode::going_away));
  EXPECT_EQ(cc.at("try_again_later"), static_cast<int>(CloseCode::try_again_later));
  EXPECT_EQ(cc.at("too_big"), static_cast<int>(CloseCode::too_big));
}

TEST(ServerMessages, ErrorPongByeRoundTrip) {
  ServerError e{ErrorCode::rate_limited, "slow down", false, "", ""};
  auto r = parse_server_message(serialize(e));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(std::get<ServerError>(r.value()).code, ErrorCode::rate_limited);
  EXPECT_EQ(std::get<ServerError>(r.value()).code_name, "rate_limited");

  Pong p{7u, 99.5, 123456};
  auto rp = parse_server_message(serialize(p));
  ASSERT_TRUE(rp.ok());
  EXPECT_EQ(std::get<Pong>(rp.value()).id, 7u);
  EXPECT_EQ(std::get<Pong>(rp.value()).t_ms, 99.5);
  EXPECT_EQ(std::get<Pong>(rp.value()).server_us, 123456u);

  Bye b{1001, "shutdown", "bye"};
  auto rb = parse_server_message(serialize(b));
  ASSERT_TRUE(rb.ok());
  EXPECT_EQ(std::get<Bye>(rb.value()).code, 1001);
  EXPECT_EQ(type_name(rb.value()), "bye");
}

TEST(ServerMessages, UnknownErrorCodeMapsToInternalAndKeepsName) {
  auto r = parse_server_message(R"({"type":"error","code":"quota","message":"m"})");
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::get<ServerError>(r.value()).code, ErrorCode::internal);
  EXPECT_EQ(std::get<ServerError>(r.value()).code_name, "quota");
}

TEST(ServerMessages, SerializeNeverThrowsOnInvalidUtf8) {
  ServerError e{ErrorCode::bad_json, "bad \xff byte", false, "", ""};
  auto r = parse_server_message(serialize(e));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::get<ServerError>(r.value()).code, ErrorCode::bad_json);
}

// Byte mutations of every valid vector: any outcome is fine except a crash or an unnamed code.
TEST(Robustness, MutatedVectorsNeverCrash) {
  std::mt19937 rng(2024);
  const char alphabet[] = "{}[]\":,-+.eE0123456789 tfnaluxyz\\\xff";
  int accepted = 0;
  int rejected = 0;
  for (const char* file : {"client-valid.json", "server-valid.json"}) {
    for (const auto& c : testing::load_vectors(file)) {
      const std::string base = testing::expand_raw(c);
      if (base.size() > 4096) continue;
      for (int i = 0; i < 200; ++i) {
        std::string s = base;
        for (int k = 0, n = 1 + static_cast<int>(rng() % 4); k < n; ++k) {
          s[rng() % s.size()] = alphabet[rng() % (sizeof(alphabet) - 1)];
        }
        auto rc = parse_client_message(s);
        auto rs = parse_server_message(s);
        for (bool ok : {rc.ok(), rs.ok()}) {
          if (ok) {
            ++accepted;
          } else {
            ++rejected;
          }
        }
        if (!rc.ok()) {
          ASSERT_TRUE(error_code_from_string(to_string(rc.error().code)));
        }
      }
    }
  }
  EXPECT_GT(accepted, 0);
  EXPECT_GT(rejected, 0);
}

}  // namespace
}  // namespace canopy::protocol
