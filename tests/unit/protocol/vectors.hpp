// Loads protocol/vectors/*.json for the tests (path from CANOPY_PROTOCOL_VECTORS).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace canopy::protocol::testing {

inline nlohmann::json load_vectors(const std::string& file) {
  std::ifstream in(std::string(CANOPY_PROTOCOL_VECTORS) + "/" + file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open vector file " + file);
  std::stringstream ss;
  ss << in.rdbuf();
  return nlohmann::json::parse(ss.str()).at("cases");
}

// Applies the generators described in gen_message_vectors.py: repeat {unit,count}, pad_to.
inline std::string expand_raw(const nlohmann::json& c) {
  std::string raw = c.at("raw").get<std::string>();
  if (c.contains("repeat")) {
    std::string fill;
    const auto& r = c.at("repeat");
    const auto unit = r.at("unit").get<std::string>();
    for (int i = 0, n = r.at("count").get<int>(); i < n; ++i) fill += unit;
    raw.replace(raw.find("@@"), 2, fill);
  }
  if (c.contains("pad_to")) raw.resize(c.at("pad_to").get<std::size_t>(), ' ');
  return raw;
}

inline std::vector<std::uint8_t> from_hex(const std::string& hex) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
    out.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
  }
  return out;
}

inline std::string to_hex(const std::uint8_t* data, std::size_t size) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < size; ++i) {
    out += digits[data[i] >> 4];
    out += digits[data[i] & 15];
  }
  return out;
}

}  // namespace canopy::protocol::testing
