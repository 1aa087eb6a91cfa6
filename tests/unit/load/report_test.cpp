#include "load/report.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace cl = canopy::load;

namespace {

cl::ClientStats client(int id, std::uint64_t frames, std::vector<double> lat) {
  cl::ClientStats c;
  c.id = id;
  c.frames = frames;
  c.bytes = frames * 1000;
  c.latency_ms = std::move(lat);
  c.cameras_sent = 10;
  return c;
}

cl::StepResult step(int n, double fps_each) {
  cl::StepResult s;
  s.clients = n;
  s.duration_s = 2.0;
  for (int i = 0; i < n; ++i)
    s.per_client.push_back(client(i, static_cast<std::uint64_t>(fps_each * 2.0), {10.0 * n, 20.0 * n}));
  return s;
}

cl::Options options() {
  cl::Options o;
  o.url = "ws://h:1/ws";
  o.report = "r.json";
  return o;
}

std::size_t count_colour(const canopy::image::Image& img, int r, int g, int b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < img.pixels.size(); i += 4)
    n += img.pixels[i] == r && img.pixels[i + 1] == g && img.pixels[i + 2] == b;
  return n;
}

}  // namespace

TEST(Totals, SumsClientsAndPoolsLatency) {
  cl::StepResult s = step(2, 10.0);
  s.per_client[1].latency_ms = {100.0};
  const cl::Totals t = cl::totals(s);
  EXPECT_EQ(t.frames, 40u);
  EXPECT_DOUBLE_EQ(t.fps, 20.0);
  EXPECT_DOUBLE_EQ(t.bytes_per_s, 20000.0);
  EXPECT_EQ(t.latency.count, 3u);
  EXPECT_DOUBLE_EQ(t.latency.max, 100.0);
  EXPECT_EQ(t.clients_with_frames, 2);
}

TEST(StepFailed, ErrorOrNoFrames) {
  cl::StepResult s = step(2, 5.0);
  EXPECT_FALSE(cl::step_failed(s));
  s.per_client[0].errors["out_of_range"] = 1;
  EXPECT_TRUE(cl::step_failed(s));
  s = step(2, 5.0);
  s.per_client[1].frames = 0;
  EXPECT_TRUE(cl::step_failed(s));
}

TEST(Report, WellFormedJson) {
  cl::Options o = options();
  cl::StepResult s = step(3, 5.0);
  s.per_client[2].errors["bad_frame"] = 2;
  s.per_client[2].close_codes = {1001};
  const nlohmann::json j = cl::report_json(o, {s});
  EXPECT_EQ(j["tool"], "canopy-load");
  EXPECT_FALSE(j["ok"].get<bool>());
  ASSERT_EQ(j["steps"].size(), 1u);
  const auto& st = j["steps"][0];
  EXPECT_EQ(st["clients"], 3);
  EXPECT_FALSE(st["ok"].get<bool>());
  ASSERT_EQ(st["per_client"].size(), 3u);
  EXPECT_EQ(st["per_client"][2]["errors"]["bad_frame"], 2);
  EXPECT_EQ(st["per_client"][2]["close_codes"][0], 1001);
  EXPECT_DOUBLE_EQ(st["per_client"][0]["fps"].get<double>(), 5.0);
  for (const char* k : {"p50", "p95", "p99", "max", "count", "mean"})
    EXPECT_TRUE(st["totals"]["latency_ms"].contains(k)) << k;
  EXPECT_FALSE(j.contains("capacity"));
  // Round trip through text.
  EXPECT_EQ(nlohmann::json::parse(j.dump()), j);
}

TEST(Report, SweepAddsCapacity) {
  cl::Options o = options();
  o.sweep = {1, 2, 4};
  const nlohmann::json j = cl::report_json(o, {step(1, 30), step(2, 25), step(4, 15)}, "c.png");
  EXPECT_TRUE(j["ok"].get<bool>());
  ASSERT_EQ(j["capacity"].size(), 3u);
  EXPECT_EQ(j["capacity"][2]["clients"], 4);
  EXPECT_DOUBLE_EQ(j["capacity"][2]["fps"].get<double>(), 60.0);
  EXPECT_DOUBLE_EQ(j["capacity"][2]["fps_per_client"].get<double>(), 15.0);
  EXPECT_EQ(j["plot"], "c.png");
}

TEST(Tables, OneRowPerClientPlusTotal) {
  const std::string t = cl::summary_table(step(3, 5.0));
  std::istringstream in(t);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) ++lines;
  EXPECT_EQ(lines, 1 + 3 + 1);
  EXPECT_NE(t.find("total"), std::string::npos);
  const std::string c = cl::capacity_table({step(1, 30), step(2, 25)});
  EXPECT_NE(c.find("50.0"), std::string::npos);  // 2 clients x 25 fps
}

TEST(Tables, TheHostsLoadWhenMeasured) {
  cl::StepResult s = step(1, 30);
  EXPECT_EQ(cl::summary_table(s).find("host CPU"), std::string::npos);
  EXPECT_TRUE(cl::step_json(s)["host"].is_null());
  s.host = canopy::app::HostLoad{0.05, 0.75, 0.18, 0.02, 2.0};
  EXPECT_NE(
      cl::summary_table(s).find("host CPU: canopy-load 5 %, other processes (a local server) 75 %, "
                                "idle 18 %, steal 2 %"),
      std::string::npos)
      << cl::summary_table(s);
  const nlohmann::json h = cl::step_json(s)["host"];
  EXPECT_DOUBLE_EQ(h["steal_fraction"].get<double>(), 0.02);
  EXPECT_DOUBLE_EQ(h["other_cpu_fraction"].get<double>(), 0.75);
  EXPECT_DOUBLE_EQ(h["seconds"].get<double>(), 2.0);  // the window the shares cover
}

TEST(Plot, DrawsBothSeriesAndAxes) {
  const canopy::image::Image img = cl::plot_capacity({step(1, 30), step(2, 25), step(4, 15)}, 400, 300);
  EXPECT_EQ(img.width, 400);
  EXPECT_EQ(img.height, 300);
  EXPECT_GT(count_colour(img, 31, 119, 180), 100u);   // fps series + left axis
  EXPECT_GT(count_colour(img, 255, 127, 14), 100u);   // latency series + right axis
  EXPECT_GT(count_colour(img, 255, 255, 255), 400u * 300u / 2);  // mostly background
  // Axis titles: the FPS title above the left axis (x 60, top 24) in the series' colour, the
  // latency title above the right axis, CLIENTS under the tick labels (rows 284-294).
  const auto count_in = [&](int x0, int y0, int x1, int y1, int r, int g, int b) {
    std::size_t n = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const std::uint8_t* p =
            img.pixels.data() + (std::size_t(y) * std::size_t(img.width) + std::size_t(x)) * 4;
        n += p[0] == r && p[1] == g && p[2] == b;
      }
    return n;
  };
  EXPECT_GT(count_in(40, 6, 80, 18, 31, 119, 180), 40u);
  EXPECT_GT(count_in(310, 6, 370, 18, 255, 127, 14), 40u);
  EXPECT_GT(count_in(160, 284, 240, 296, 40, 40, 40), 60u);
  const canopy::image::Image empty = cl::plot_capacity({}, 10, 10);  // grown to the minimum
  EXPECT_EQ(empty.width, 160);
}

TEST(Plot, WritesPng) {
  const auto dir = std::filesystem::temp_directory_path() / "canopy-load-report-test";
  std::filesystem::create_directories(dir);
  const std::string png = (dir / "c.png").string();
  std::string err;
  ASSERT_TRUE(canopy::image::write_image(cl::plot_capacity({step(1, 30), step(2, 20)}), png, err)) << err;
  canopy::image::Image back;
  ASSERT_TRUE(canopy::image::read_image(png, back, err)) << err;
  EXPECT_EQ(back.width, 640);
  std::filesystem::remove_all(dir);
}

TEST(WriteJson, AtomicAndReadable) {
  const auto dir = std::filesystem::temp_directory_path() / "canopy-load-json-test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "r.json").string();
  std::string err;
  ASSERT_TRUE(cl::write_json({{"a", 1}}, path, err)) << err;
  std::ifstream in(path);
  EXPECT_EQ(nlohmann::json::parse(in)["a"], 1);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  EXPECT_FALSE(cl::write_json({{"a", 1}}, (dir / "no" / "such" / "r.json").string(), err));
  EXPECT_FALSE(err.empty());
  std::filesystem::remove_all(dir);
}

TEST(PlotPath, DerivedFromReport) {
  EXPECT_EQ(cl::default_plot_path("out/r.json"), "out/r-capacity.png");
  EXPECT_EQ(cl::default_plot_path("r"), "r-capacity.png");
}
