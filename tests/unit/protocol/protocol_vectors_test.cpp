// Shared vectors (protocol/vectors/), the same files the Node tests read.
#include "protocol/protocol.hpp"

#include "vectors.hpp"

#include <gtest/gtest.h>

namespace canopy::protocol {
namespace {

using nlohmann::json;
using testing::expand_raw;
using testing::load_vectors;

// Every key of `expect` must be present in `actual` with an equal value (numbers by value).
void expect_subset(const json& expect, const json& actual, const std::string& name) {
  for (const auto& [key, value] : expect.items()) {
    ASSERT_TRUE(actual.contains(key)) << name << ": missing " << key << " in " << actual.dump();
    EXPECT_EQ(actual.at(key), value) << name << ": field " << key;
  }
}

template <class Parse>
void check_valid(const std::string& file, Parse parse) {
  const json cases = load_vectors(file);
  ASSERT_GT(cases.size(), 10u);
  for (const auto& c : cases) {
    const std::string name = c.at("name");
    auto r = parse(expand_raw(c));
    ASSERT_TRUE(r.ok()) << name << ": " << to_string(r.error().code) << " " << r.error().message;
    EXPECT_EQ(type_name(r.value()), c.at("type").get<std::string>()) << name;
    const json round = json::parse(serialize(r.value()));
    EXPECT_EQ(round.at("type"), c.at("type")) << name;
    if (c.contains("expect")) expect_subset(c.at("expect"), round, name);
    // Serialize -> parse must give the same message again.
    auto again = parse(serialize(r.value()));
    ASSERT_TRUE(again.ok()) << name << ": re-parse failed: " << again.error().message;
    EXPECT_EQ(json::parse(serialize(again.value())), round) << name;
  }
}

template <class Parse>
void check_invalid(const std::string& file, Parse parse) {
  const json cases = load_vectors(file);
  ASSERT_GT(cases.size(), 10u);
  for (const auto& c : cases) {
    const std::string name = c.at("name");
    auto r = parse(expand_raw(c));
    ASSERT_FALSE(r.ok()) << name << ": parsed as " << type_name(r.value());
    EXPECT_EQ(to_string(r.error().code), c.at("code").get<std::string>())
        << name << ": " << r.error().message;
    EXPECT_EQ(r.error().field, c.value("field", std::string())) << name;
    EXPECT_FALSE(r.error().message.empty()) << name;
  }
}

TEST(ProtocolVectors, ClientValid) { check_valid("client-valid.json", parse_client_message); }
TEST(ProtocolVectors, ClientInvalid) {
  check_invalid("client-invalid.json", parse_client_message);
}
TEST(ProtocolVectors, ServerValid) { check_valid("server-valid.json", parse_server_message); }
TEST(ProtocolVectors, ServerInvalid) {
  check_invalid("server-invalid.json", parse_server_message);
}

TEST(ProtocolVectors, CountsMeetTheBrief) {
  EXPECT_GE(load_vectors("client-valid.json").size() + load_vectors("client-invalid.json").size(),
            40u);
}

// The serializer must produce exactly the welcome/stats the vectors hold (which Node validates).
TEST(ProtocolVectors, SerializeWelcomeMatchesVector) {
  Welcome w;
  w.session = "s-0001";
  w.server = "canopy/0.1.0";
  w.server_us = 1234567;
  w.scene = Bounds{{-200, 0, -200}, {200, 31.5, 200}};
  w.instances = 160;
  w.spawn = CameraPose{{0, 1.7, 150}, 0, -5, 60};
  w.limits.max_width = 1920;
  w.limits.max_height = 1080;
  w.limits.max_target_fps = 120;
  w.limits.min_quality = 30;
  w.limits.max_quality = 95;
  json expected;
  for (const auto& c : load_vectors("server-valid.json")) {
    if (c.at("name") == "welcome-full") expected = json::parse(c.at("raw").get<std::string>());
  }
  EXPECT_EQ(json::parse(serialize(w)), expected);
}

TEST(ProtocolVectors, SerializeStatsMatchesVector) {
  Stats s{9000000, 29.8, 30, 800, 600, Mode::impostor, 12.5, 8.25, 2.5, 21.75, 268, 3,
          14500000, 142, 17, 0.93, 0.012};
  json expected;
  for (const auto& c : load_vectors("server-valid.json")) {
    if (c.at("name") == "stats-full") expected = json::parse(c.at("raw").get<std::string>());
  }
  EXPECT_EQ(json::parse(serialize(s)), expected);
}

TEST(ProtocolVectors, HeaderValidDecodesAndEncodes) {
  const json cases = load_vectors("header-valid.json");
  ASSERT_GE(cases.size(), 8u);
  for (const auto& c : cases) {
    const std::string name = c.at("name");
    auto bytes = testing::from_hex(c.at("hex"));
    auto r = decode_frame_header(bytes.data(), bytes.size());
    ASSERT_TRUE(std::holds_alternative<DecodedHeader>(r))
        << name << ": " << to_string(std::get<HeaderError>(r));
    const auto& d = std::get<DecodedHeader>(r);
    const json& f = c.at("header");
    const FrameHeader& h = d.header;
    EXPECT_EQ(h.version, f.at("version").get<int>()) << name;
    EXPECT_EQ(h.codec, f.at("codec").get<int>()) << name;
    EXPECT_EQ(h.header_length, f.at("header_length").get<int>()) << name;
    EXPECT_EQ(h.frame_id, f.at("frame_id").get<std::uint32_t>()) << name;
    EXPECT_EQ(h.camera_seq, f.at("camera_seq").get<std::uint32_t>()) << name;
    EXPECT_EQ(h.width, f.at("width").get<int>()) << name;
    EXPECT_EQ(h.height, f.at("height").get<int>()) << name;
    EXPECT_EQ(h.render_us, f.at("render_us").get<std::uint32_t>()) << name;
    EXPECT_EQ(h.encode_us, f.at("encode_us").get<std::uint32_t>()) << name;
    EXPECT_EQ(h.flags, f.at("flags").get<int>()) << name;
    EXPECT_EQ(h.recv_us, f.at("recv_us").get<std::uint64_t>()) << name;
    EXPECT_EQ(h.send_us, f.at("send_us").get<std::uint64_t>()) << name;
    EXPECT_EQ(d.payload_offset, c.at("payload_offset").get<std::size_t>()) << name;
    EXPECT_EQ(d.payload_size, c.at("payload_size").get<std::size_t>()) << name;
    if (c.at("encode").get<bool>()) {
      auto out = encode_frame_header(h);
      EXPECT_EQ(testing::to_hex(out.data(), out.size()),
                c.at("hex").get<std::string>().substr(0, 2 * kFrameHeaderSize))
          << name;
    }
  }
}

TEST(ProtocolVectors, HeaderInvalidRejected) {
  const json cases = load_vectors("header-invalid.json");
  ASSERT_GE(cases.size(), 8u);
  for (const auto& c : cases) {
    const std::string name = c.at("name");
    auto bytes = testing::from_hex(c.at("hex"));
    auto r = decode_frame_header(bytes.data(), bytes.size());
    ASSERT_TRUE(std::holds_alternative<HeaderError>(r)) << name;
    EXPECT_EQ(to_string(std::get<HeaderError>(r)), c.at("error").get<std::string>()) << name;
  }
}

}  // namespace
}  // namespace canopy::protocol
