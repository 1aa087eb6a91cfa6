// canopy-bench as a process: usage errors, and a short real run whose report has every field
// of the DESIGN.md contract with plausible values.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Exec {
  int code = -1;
  std::string output;  // stdout + stderr
};

Exec run(const std::string& args) {
  Exec r;
  const std::string cmd = std::string(CANOPY_BENCH_EXE) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// One --frame-log row's fields, an empty last one included (the PSNR of a frame not compared).
std::vector<std::string> csv_fields(const std::string& line) {
  std::vector<std::string> cols;
  std::stringstream ss(line);
  for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  if (!line.empty() && line.back() == ',') cols.emplace_back();  // getline drops it
  return cols;
}

TEST(BenchCli, UsageErrorsExitTwoWithOneLine) {
  for (const char* args :
       {"", "--scene s.json", "--scene s.json --report r.json --mode fast",
        "--scene s.json --report r.json --width 12x",
        "--scene s.json --report r.json --planner best", "--scene s.json --report r.json --bogus 1",
        "--scene s.json --report r.json --duration",
        "--scene s.json --report r.json --reference-shift -1",
        "--scene s.json --report r.json --reference-shift 5",
        "--scene s.json --report r.json --camera-rate -1",
        "--scene s.json --report r.json --camera-rate 2000",
        "--scene s.json --report r.json --camera-jitter 5"}) {
    const Exec r = run(args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << args << ": " << r.output;
    EXPECT_EQ(r.output.rfind("canopy-bench: ", 0), 0u) << r.output;
  }
  const Exec unwritable =
      run("--scene server/scenes/thesis-4k-80.json --report /tmp/x.json --frame-log "
          "/nonexistent/f.csv");
  EXPECT_EQ(unwritable.code, 3) << unwritable.output;
  EXPECT_NE(unwritable.output.find("--frame-log"), std::string::npos) << unwritable.output;
  const Exec missing = run("--scene /nonexistent.json --report /tmp/x.json");
  EXPECT_EQ(missing.code, 3) << missing.output;
  const Exec help = run("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.output.find("--reference-every"), std::string::npos);
  EXPECT_NE(help.output.find("--reference-shift"), std::string::npos);
}

TEST(BenchCli, ShortImpostorRunWritesTheWholeReport) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("canopy-bench-test-" + std::to_string(getpid()));
  fs::create_directories(dir);
  {
    std::ofstream(dir / "scene.json") << R"({"seed": 5, "terrain": {"size": [40, 40], "relief": 4},
      "species": [{"name": "t", "preset": "thesis-4k", "seed": 2, "count": 12}],
      "impostors": {"cache_mb": 8, "max_texels": 128, "all_true_fraction": -1}})";
  }  // twelve small trees fit the budget true: all_true_fraction off, so the run bakes
  const fs::path report = dir / "report.json", log = dir / "frames.csv";
  const Exec r = run("--scene " + (dir / "scene.json").string() +
                     " --mode impostor --fixed-dt 0.1 "
                     "--duration 2 --width 96 --height 64 --reference-every 5 --quiet --report " +
                     report.string() + " --frame-log " + log.string());
  ASSERT_EQ(r.code, 0) << r.output;
  {  // one row per frame, numbered, each with the header's 31 columns and a positive time;
     // the last, the PSNR, filled on the frames compared (every 5th) and only there
    std::ifstream lf(log);
    std::string line;
    ASSERT_TRUE(std::getline(lf, line));
    EXPECT_EQ(line.rfind("frame,t_s,frame_ms,timed,", 0), 0u) << line;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 30) << line;
    EXPECT_EQ(line.substr(line.rfind(',') + 1), "psnr_db");
    int rows = 0, bakes = 0;
    while (std::getline(lf, line)) {
      const std::vector<std::string> cols = csv_fields(line);
      ASSERT_EQ(cols.size(), 31u) << line;
      if (rows % 5 == 0) {
        ASSERT_FALSE(cols[30].empty()) << line;
        EXPECT_GT(std::stod(cols[30]), 5.0) << line;
        EXPECT_LE(std::stod(cols[30]), 99.0) << line;
      } else {
        EXPECT_TRUE(cols[30].empty()) << line;
      }
      // The scene quality's parts: its worst tree, at most the weighted mean, at most 1.
      const double q_min = std::stod(cols[28]), q_mean = std::stod(cols[29]);
      EXPECT_GT(q_min, 0.0) << line;
      EXPECT_LE(q_min, q_mean + 1e-4) << line;
      EXPECT_LE(q_mean, 1.0) << line;
      EXPECT_EQ(std::stoi(cols[0]), rows);
      EXPECT_NEAR(std::stod(cols[1]), 0.1 * rows, 1e-6) << "--fixed-dt 0.1";
      EXPECT_GT(std::stod(cols[2]), 0.0);
      bakes += std::stoi(cols[6]);
      EXPECT_NEAR(std::stod(cols[15]), 50.0, 1e-3) << "budget of the default 20 FPS target";
      EXPECT_GT(std::stod(cols[20]), 0.0) << "planned time: the trees' draws at least";
      ++rows;
    }
    EXPECT_EQ(rows, 20);
    EXPECT_GT(bakes, 0);
  }
  std::ifstream f(report);
  const nlohmann::json j = nlohmann::json::parse(f);
  for (const char* key : {"mode",
                          "scene",
                          "instances",
                          "triangles_per_model",
                          "width",
                          "height",
                          "target_fps",
                          "duration_s",
                          "frames",
                          "fps",
                          "frame_ms",
                          "impostors_displayed",
                          "failures",
                          "failure_rate",
                          "pops",
                          "mean_scene_quality",
                          "impostor_renders",
                          "cache",
                          "reference",
                          "floor_bound_fraction",
                          "lead_fraction",
                          "host"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["mode"], "impostor");
  EXPECT_EQ(j["instances"], 12);
  EXPECT_EQ(j["triangles_per_model"], 4254);
  EXPECT_EQ(j["frames"], 20) << "--fixed-dt 0.1 over 2 s";
  EXPECT_GT(j["fps"]["mean"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["fps"]["warmup_s"].get<double>(), 0.5) << "a quarter of 2 s";
  EXPECT_GT(j["fps"]["after_warmup"].get<double>(), 0.0);  // frames 5-19
  EXPECT_LE(j["frame_ms"]["p50"].get<double>(), j["frame_ms"]["p95"].get<double>());
  EXPECT_LE(j["frame_ms"]["p95"].get<double>(), j["frame_ms"]["max"].get<double>());
  EXPECT_GE(j["failure_rate"].get<double>(), 0.0);
  EXPECT_LE(j["failure_rate"].get<double>(), 1.0);
  EXPECT_GT(j["impostor_renders"].get<int>(), 0);
  EXPECT_GE(j["floor_bound_fraction"].get<double>(), 0.0);
  EXPECT_LE(j["floor_bound_fraction"].get<double>(), 1.0);
  // The scripted path moves steadily after its start: GREMM's bakes lead it in some frames.
  EXPECT_GT(j["lead_fraction"].get<double>(), 0.0);
  EXPECT_LE(j["lead_fraction"].get<double>(), 1.0);
  if (!j["host"].is_null()) {  // Linux: the machine's CPU shares during the run
    const auto& host = j["host"];
    const double sum = host["own_cpu_fraction"].get<double>() +
                       host["other_cpu_fraction"].get<double>() +
                       host["idle_fraction"].get<double>() + host["steal_fraction"].get<double>();
    EXPECT_NEAR(sum, 1.0, 1e-6);
    EXPECT_GT(host["own_cpu_fraction"].get<double>(), 0.0) << "the bench itself ran";
    EXPECT_GE(host["cpus"].get<int>(), 1);
  }
  EXPECT_LE(j["cache"]["bytes"].get<double>(), 8.0 * 1024 * 1024) << "cache_mb respected";
  EXPECT_EQ(j["reference"]["frames_compared"], 4);
  EXPECT_GT(j["reference"]["psnr_db_mean"].get<double>(), 10.0);
  // Averaging 4x4 blocks first can only lower the squared error (a block's mean difference,
  // squared, is at most its mean squared difference), up to 8-bit rounding.
  EXPECT_GE(j["reference"]["psnr_box4_db_mean"].get<double>(),
            j["reference"]["psnr_db_mean"].get<double>() - 0.01);
  EXPECT_GE(j["reference"]["psnr_box4_db_min"].get<double>(),
            j["reference"]["psnr_db_min"].get<double>() - 0.01);
  // The medians lie between the minimum and the cap; exact frames are counted.
  for (const char* m : {"psnr_db", "psnr_box4_db"}) {
    const double median = j["reference"][std::string(m) + "_median"].get<double>();
    EXPECT_GE(median, j["reference"][std::string(m) + "_min"].get<double>()) << m;
    EXPECT_LE(median, 99.0) << m;
  }
  EXPECT_GE(j["reference"]["exact_frames"].get<int>(), 0);
  EXPECT_LE(j["reference"]["exact_frames"].get<int>(), 4);
  // The default --reference-shift: true geometry against itself a quarter pixel off differs
  // (under 99 dB, the cap for equal images), yet far less than a blank frame would.
  const auto& shifted = j["reference"]["shifted_true"];
  ASSERT_TRUE(shifted.is_object()) << j["reference"].dump();
  EXPECT_DOUBLE_EQ(shifted["pixels"].get<double>(), 0.25);
  EXPECT_GT(shifted["psnr_db_mean"].get<double>(), 10.0);
  EXPECT_LT(shifted["psnr_db_mean"].get<double>(), 99.0);
  EXPECT_GE(shifted["psnr_box4_db_mean"].get<double>(),
            shifted["psnr_db_mean"].get<double>() - 0.01);
  fs::remove_all(dir);
}

// --camera-rate: frames at 10 a second (--fixed-dt 0.1) from a camera sampled 4 times a second
// (at 0, 0.25, 0.5 ... s) are drawn from the newest sample, so 8 of the 20 frames have a new
// one (at 0, 0.3, 0.5, 0.8, 1.0, 1.3, 1.5 and 1.8 s) and a frame's sample is 0, 100, 200, 50
// or 150 ms old in turn: 100 ms on average. Only frames with a new sample can lead (the planner
// has the samples' times), the first two not (no velocity, then none to compare it with).
TEST(BenchCli, CameraRateDrawsEachFrameFromTheNewestSample) {
  namespace fs = std::filesystem;
  const fs::path report =
      fs::temp_directory_path() / ("canopy-bench-rate-" + std::to_string(getpid()) + ".json");
  const std::string common =
      "--scene server/scenes/thesis-4k-80.json --mode impostor --fixed-dt 0.1 "
      "--duration 2 --width 96 --height 64 --quiet --report " +
      report.string();
  Exec r = run(common + " --camera-rate 4");
  ASSERT_EQ(r.code, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
  ASSERT_TRUE(j["camera"].is_object()) << j.dump();
  EXPECT_EQ(j["camera"]["frames_with_new_sample"], 8);
  EXPECT_NEAR(j["camera"]["sample_age_ms_mean"].get<double>(), 100.0, 1e-6);
  EXPECT_GT(j["lead_fraction"].get<double>(), 0.0);
  EXPECT_LE(j["lead_fraction"].get<double>(), 6.0 / 20.0 + 1e-9);
  // Sampled as often as the frames but up to 150 ms late: some frames see no new sample, and
  // the samples drawn are older than the frames' own times.
  r = run(common + " --camera-rate 10 --camera-jitter 150");
  ASSERT_EQ(r.code, 0) << r.output;
  j = nlohmann::json::parse(std::ifstream(report));
  EXPECT_DOUBLE_EQ(j["camera"]["jitter_ms"].get<double>(), 150.0);
  EXPECT_LT(j["camera"]["frames_with_new_sample"].get<int>(), 20);
  EXPECT_GT(j["camera"]["frames_with_new_sample"].get<int>(), 5);
  EXPECT_GT(j["camera"]["sample_age_ms_mean"].get<double>(), 0.0);
  EXPECT_LT(j["camera"]["sample_age_ms_mean"].get<double>(), 250.0);
  // Off by default: each frame at its own time.
  r = run(common);
  ASSERT_EQ(r.code, 0) << r.output;
  j = nlohmann::json::parse(std::ifstream(report));
  EXPECT_TRUE(j["camera"].is_null());
  fs::remove(report);
}

// floor_bound_fraction counts the frames whose draws alone exceed the budget: none at a loose
// target; nearly all when every tree is critical (true geometry) and the budget is 1 ms.
TEST(BenchCli, FloorBoundFractionCountsFramesWhoseDrawsExceedTheBudget) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("canopy-bench-floor-" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string trees =
      R"("species": [{"name": "t", "preset": "thesis-4k", "seed": 2, "count": 12}])";
  {
    std::ofstream(dir / "loose.json")
        << R"({"seed": 5, "terrain": {"size": [40, 40], "relief": 4}, )" << trees << "}";
    std::ofstream(dir / "bound.json")
        << R"({"seed": 5, "terrain": {"size": [40, 40], "relief": 4}, )" << trees
        << R"(, "impostors": {"critical_threshold": 1e-6})"
        << "}";
  }
  double fraction[2] = {-1, -1};
  int i = 0;
  for (const char* scene : {"loose.json", "bound.json"}) {
    const fs::path report = dir / (std::string("r-") + scene);
    const Exec r = run("--scene " + (dir / scene).string() + " --mode impostor --fixed-dt 0.1 " +
                       "--duration 2 --width 96 --height 64 --quiet --report " + report.string() +
                       (i == 0 ? " --target-fps 0.5" : " --target-fps 1000"));
    ASSERT_EQ(r.code, 0) << r.output;
    std::ifstream f(report);
    fraction[i++] = nlohmann::json::parse(f)["floor_bound_fraction"].get<double>();
  }
  EXPECT_EQ(fraction[0], 0.0) << "a 2 s budget leaves free time in every frame";
  EXPECT_GE(fraction[1], 0.9) << "12 trees of 4,254 triangles drawn true take more than 1 ms";
  fs::remove_all(dir);
}

// A budget that affords the whole view true (impostors.all_true_fraction, on by default) gets
// the exact picture: no impostor drawn, every reference frame equal to the impostored one; the
// time left bakes impostors for when the view no longer fits. Not on a guess: the first frame
// has no measured cost yet, so it bakes as usual; from the second on the view is drawn true.
TEST(BenchCli, ALooseBudgetDrawsTheWholeViewTrueAndExact) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("canopy-bench-all-" + std::to_string(getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "scene.json") << R"({"seed": 5, "terrain": {"size": [40, 40], "relief": 4},
      "species": [{"name": "t", "preset": "thesis-4k", "seed": 2, "count": 12}]})";
  const fs::path report = dir / "r.json", log = dir / "frames.csv";
  const Exec r = run("--scene " + (dir / "scene.json").string() +
                     " --mode impostor --target-fps 2 --fixed-dt 0.1 --duration 2 --width 96"
                     " --height 64 --reference-every 5 --quiet --report " +
                     report.string() + " --frame-log " + log.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream lf(log);
  std::string line;
  ASSERT_TRUE(std::getline(lf, line));  // the header
  int rows = 0, first_impostors = -1;
  while (std::getline(lf, line)) {
    const std::vector<std::string> cols = csv_fields(line);
    ASSERT_GE(cols.size(), 30u) << line;
    const int impostors = std::stoi(cols[12]), all_true = std::stoi(cols[27]);
    if (rows == 0) {
      first_impostors = impostors;
      EXPECT_EQ(all_true, 0) << "frame 0: nothing measured, the whole view not drawn true";
      EXPECT_GT(std::stoi(cols[6]), 0) << "frame 0 bakes";
    } else {
      EXPECT_EQ(all_true, 1) << line;
      EXPECT_EQ(impostors, 0) << line;
      EXPECT_DOUBLE_EQ(std::stod(cols[28]), 1.0) << "every tree true at LOD 0: " << line;
      if (rows % 5 == 0) {
        ASSERT_EQ(cols.size(), 31u) << line;
        EXPECT_DOUBLE_EQ(std::stod(cols[30]), 99.0) << "pixel for pixel: " << line;
      }
    }
    ++rows;
  }
  EXPECT_EQ(rows, 20);
  std::ifstream f(report);
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["impostors_displayed"], first_impostors) << "only the first frame shows any";
  EXPECT_GT(j["impostor_renders"].get<int>(), 0);
  EXPECT_EQ(j["reference"]["frames_compared"], 4);
  EXPECT_EQ(j["reference"]["exact_frames"], 3) << "frames 5, 10 and 15; not frame 0";
  EXPECT_DOUBLE_EQ(j["reference"]["psnr_db_median"].get<double>(), 99.0);
  EXPECT_LT(j["reference"]["psnr_db_min"].get<double>(), 99.0) << "frame 0 shows impostors";
  fs::remove_all(dir);
}

TEST(BenchCli, TrueModeLeavesImpostorFieldsNull) {
  namespace fs = std::filesystem;
  const fs::path report = fs::temp_directory_path() / ("canopy-bench-true-" + std::to_string(getpid()) + ".json");
  const Exec r = run("--scene server/scenes/thesis-4k-80.json --mode true --fixed-dt 0.5 --duration 1 "
                    "--width 64 --height 48 --quiet --report " + report.string());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream f(report);
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["mode"], "true");
  EXPECT_TRUE(j["failure_rate"].is_null());
  EXPECT_TRUE(j["cache"].is_null());
  EXPECT_TRUE(j["floor_bound_fraction"].is_null());
  EXPECT_TRUE(j["lead_fraction"].is_null());
  EXPECT_EQ(j["frames"], 2);
  EXPECT_GT(j["triangles_per_second"].get<double>(), 0.0);
  fs::remove(report);
}

}  // namespace
