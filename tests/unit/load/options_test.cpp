#include "load/options.hpp"

#include <gtest/gtest.h>

#include "load/runner.hpp"

namespace cl = canopy::load;

namespace {
std::vector<std::string> base() {
  return {"--url", "ws://127.0.0.1:8080/ws", "--clients", "4", "--duration", "5", "--report", "r.json"};
}
std::vector<std::string> with(std::vector<std::string> extra) {
  std::vector<std::string> a = base();
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}
}  // namespace

TEST(Url, ParsesHostPortPath) {
  cl::Url u;
  ASSERT_TRUE(cl::parse_url("ws://127.0.0.1:9001/ws?x=1", u));
  EXPECT_EQ(u.host, "127.0.0.1");
  EXPECT_EQ(u.port, 9001);
  EXPECT_EQ(u.path, "/ws?x=1");
  ASSERT_TRUE(cl::parse_url("ws://localhost", u));
  EXPECT_EQ(u.port, 80);
  EXPECT_EQ(u.path, "/");
}

TEST(Url, RejectsOtherSchemesAndBadPorts) {
  cl::Url u;
  EXPECT_FALSE(cl::parse_url("wss://h:1/ws", u));
  EXPECT_FALSE(cl::parse_url("http://h:1/ws", u));
  EXPECT_FALSE(cl::parse_url("ws://h:0/ws", u));
  EXPECT_FALSE(cl::parse_url("ws://h:70000/ws", u));
  EXPECT_FALSE(cl::parse_url("ws://h:12x/ws", u));
  EXPECT_FALSE(cl::parse_url("ws://:80/ws", u));
}

TEST(Options, FullCommandLine) {
  const auto r = cl::parse_args(
      with({"--path", "orbit", "--fps", "20", "--width", "320", "--height=240", "--verify",
            "--reconnect", "--token", "a b", "--seed", "9", "--cookie", "canopy_route=ab; x=1"}));
  ASSERT_TRUE(r.ok()) << r.error;
  const cl::Options& o = r.options;
  EXPECT_EQ(o.target.port, 8080);
  EXPECT_EQ(o.clients, 4);
  EXPECT_DOUBLE_EQ(o.duration_s, 5.0);
  EXPECT_EQ(o.path, cl::PathKind::orbit);
  EXPECT_DOUBLE_EQ(o.fps, 20.0);
  EXPECT_EQ(o.width, 320);
  EXPECT_EQ(o.height, 240);
  EXPECT_TRUE(o.verify);
  EXPECT_TRUE(o.reconnect);
  EXPECT_EQ(o.token, "a b");
  EXPECT_EQ(o.cookie, "canopy_route=ab; x=1");
  EXPECT_EQ(o.seed, 9u);
}

TEST(Options, PathKinds) {
  EXPECT_EQ(cl::parse_args(with({"--path", "random"})).options.path, cl::PathKind::random);
  EXPECT_EQ(cl::parse_args(base()).options.path, cl::PathKind::flythrough);
  const auto f = cl::parse_args(with({"--path", "keys.json"}));
  EXPECT_EQ(f.options.path, cl::PathKind::file);
  EXPECT_EQ(f.options.path_file, "keys.json");
}

TEST(Options, SweepList) {
  auto r = cl::parse_args({"--url", "ws://h:1/ws", "--sweep", "1,2,4,8", "--duration", "3", "--report", "r.json"});
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.options.sweep, (std::vector<int>{1, 2, 4, 8}));
  for (const char* bad : {"1,,2", "1,2,", "0,1", "a", "-1"})
    EXPECT_FALSE(cl::parse_args(with({"--sweep", bad})).ok()) << bad;
}

TEST(Options, StrictErrors) {
  EXPECT_FALSE(cl::parse_args({"--clients", "1", "--duration", "1", "--report", "r"}).ok());  // no url
  EXPECT_FALSE(cl::parse_args({"--url", "ws://h:1/ws", "--clients", "1", "--duration", "1"}).ok());
  EXPECT_FALSE(cl::parse_args(with({"--bogus"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--fps", "12x"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--fps", "0"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--fps", "nan"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--width", "8"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--width", "320.5"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--clients", "4"})).ok());  // given twice
  EXPECT_FALSE(cl::parse_args(with({"--verify=1"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"stray"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--token"})).ok());  // missing value
  EXPECT_FALSE(cl::parse_args(with({"--token", std::string(1025, 'x')})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--cookie", ""})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--cookie", "noequals"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--cookie", "a=b\r\nX-Evil: 1"})).ok());
  EXPECT_FALSE(cl::parse_args(with({"--cookie", "a=" + std::string(1023, 'x')})).ok());
  EXPECT_TRUE(cl::parse_args(with({"--cookie", "a=" + std::string(1022, 'x')})).ok());
  const auto r = cl::parse_args(with({"--clients", "x"}));
  EXPECT_NE(r.error.find("--clients"), std::string::npos) << r.error;
}

TEST(Options, HelpNeedsNothingElse) {
  const auto r = cl::parse_args({"--help"});
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r.options.help);
  EXPECT_NE(cl::help_text().find("--sweep"), std::string::npos);
}

TEST(Options, TokenGoesIntoTheQueryPercentEncoded) {
  EXPECT_EQ(cl::path_with_token("/ws", ""), "/ws");
  EXPECT_EQ(cl::path_with_token("/ws", "a b&c"), "/ws?token=a%20b%26c");
  EXPECT_EQ(cl::path_with_token("/ws?x=1", "t"), "/ws?x=1&token=t");
}
