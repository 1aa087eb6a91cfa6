// canopy-treegen CLI, run as a process: stats JSON, output files, bad input -> one-line error and
// the named exit code (2 usage, 3 io).
#include <nlohmann/json.hpp>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#ifndef CANOPY_TREEGEN_BIN
#error "CANOPY_TREEGEN_BIN (path of the canopy-treegen binary) must be defined by the build"
#endif

namespace fs = std::filesystem;

namespace {

constexpr int kUsage = 2;
constexpr int kIo = 3;

struct CliRun {
  int code = -1;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

CliRun run(const std::string& args) {
  std::string base = (fs::temp_directory_path() / ("treegen-cli-" + std::to_string(::getpid()))).string();
  std::string cmd = std::string("'") + CANOPY_TREEGEN_BIN + "' " + args + " >" + base + ".out 2>" + base + ".err";
  int status = std::system(cmd.c_str());
  CliRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  fs::remove(base + ".out");
  fs::remove(base + ".err");
  return r;
}

// A failing run: the expected code, nothing on stdout, exactly one line on stderr.
void expect_failure(const std::string& args, int code, const std::string& mentions) {
  CliRun r = run(args);
  EXPECT_EQ(r.code, code) << args << "\n" << r.err;
  EXPECT_TRUE(r.out.empty()) << args;
  ASSERT_FALSE(r.err.empty()) << args;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  EXPECT_NE(r.err.find(mentions), std::string::npos) << args << " -> " << r.err;
}

}  // namespace

TEST(TreegenCli, StatsIsOneJsonObjectAndDeterministic) {
  CliRun a = run("--species broadleaf --seed 12 --detail 0.75 --stats");
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_TRUE(a.err.empty());
  nlohmann::json j = nlohmann::json::parse(a.out);
  EXPECT_EQ(j["species"], "broadleaf");
  EXPECT_EQ(j["seed"], 12);
  EXPECT_DOUBLE_EQ(j["detail"].get<double>(), 0.75);
  EXPECT_GT(j["triangles"].get<int>(), 1000);
  EXPECT_GT(j["vertices"].get<int>(), 1000);
  EXPECT_GT(j["components"].get<int>(), 100);
  EXPECT_GT(j["bounds"]["radius"].get<double>(), 1.0);
  EXPECT_GT(j["bounds"]["height"].get<double>(), 8.0);
  std::string hash = j["hash"];
  EXPECT_EQ(hash.size(), 16u);
  EXPECT_EQ(hash.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(run("--species broadleaf --seed 12 --detail 0.75 --stats").out, a.out);
  EXPECT_NE(run("--species broadleaf --seed 13 --detail 0.75 --stats").out, a.out);
}

TEST(TreegenCli, WritesGlbAndObj) {
  std::string dir = (fs::temp_directory_path() / ("treegen-cli-files-" + std::to_string(::getpid()))).string();
  fs::create_directories(dir);
  CliRun g = run("--species conifer --seed 3 --detail 1 --lods 2 --out " + dir + "/c.glb");
  EXPECT_EQ(g.code, 0) << g.err;
  EXPECT_GT(fs::file_size(dir + "/c.glb"), 10000u);
  CliRun o = run("--species thesis-4k --seed 3 --detail 0.5 --out " + dir + "/c.obj --stats");
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(nlohmann::json::accept(o.out)) << o.out;
  EXPECT_EQ(nlohmann::json::parse(o.out)["species"], "thesis-4k");
  EXPECT_EQ(slurp(dir + "/c.obj").rfind("# canopy-treegen", 0), 0u);
  fs::remove_all(dir);
}

TEST(TreegenCli, HelpListsPresets) {
  CliRun r = run("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--species"), std::string::npos);
  EXPECT_NE(r.out.find("thesis-23k"), std::string::npos);
}

TEST(TreegenCli, BadInputIsUsageError) {
  expect_failure("--species oak --seed 1", kUsage, "unknown species 'oak'");
  expect_failure("--seed 1", kUsage, "missing --species");
  expect_failure("--species broadleaf --detail 1.5", kUsage, "--detail");
  expect_failure("--species broadleaf --detail -0.1", kUsage, "--detail");
  expect_failure("--species broadleaf --detail nan", kUsage, "--detail");
  expect_failure("--species broadleaf --detail 0.5x", kUsage, "--detail");
  expect_failure("--species broadleaf --seed 12x", kUsage, "--seed");
  expect_failure("--species broadleaf --seed -3", kUsage, "--seed");
  expect_failure("--species broadleaf --seed 99999999999999999999999", kUsage, "--seed");
  expect_failure("--species broadleaf --seed ''", kUsage, "--seed");
  expect_failure("--species broadleaf --seed", kUsage, "missing value for --seed");
  expect_failure("--species", kUsage, "missing value for --species");
  expect_failure("--species broadleaf --lods 0", kUsage, "--lods");
  expect_failure("--species broadleaf --lods 9", kUsage, "--lods");
  expect_failure("--species broadleaf --frobnicate", kUsage, "unknown argument '--frobnicate'");
  expect_failure("--species broadleaf stray", kUsage, "unknown argument 'stray'");
  expect_failure("--species broadleaf --out tree.png", kUsage, ".glb or .obj");
}

TEST(TreegenCli, UnwritableOutputIsIoError) {
  expect_failure("--species broadleaf --out /nonexistent-dir-treegen/t.glb", kIo, "/nonexistent-dir-treegen/t.glb");
  expect_failure("--species broadleaf --out /nonexistent-dir-treegen/t.obj", kIo, "/nonexistent-dir-treegen/t.obj");
}
