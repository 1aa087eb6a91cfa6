// Static-file resolution (path traversal refused), content types, Prometheus text.
#include "stream/http_util.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <vector>

namespace {

using namespace canopy::stream;
namespace fs = std::filesystem;

class StaticRoot : public ::testing::Test {
 protected:
  void SetUp() override {
    base_ = fs::temp_directory_path() / ("canopy-static-" + std::to_string(::getpid()));
    root_ = base_ / "web";
    fs::create_directories(root_ / "js");
    fs::create_directories(root_ / ".hidden");
    std::ofstream(root_ / "index.html") << "<!doctype html>";
    std::ofstream(root_ / "js" / "app.mjs") << "export {};";
    std::ofstream(root_ / "a b.css") << "body{}";
    std::ofstream(base_ / "secret.txt") << "secret";
    fs::create_symlink(base_ / "secret.txt", root_ / "link.txt");
  }
  void TearDown() override { fs::remove_all(base_); }
  fs::path base_, root_;
};

TEST_F(StaticRoot, ServesFilesWithContentTypes) {
  auto f = resolve_static(root_.string(), "/");
  ASSERT_EQ(f.status, StaticStatus::ok);
  EXPECT_EQ(fs::path(f.path).filename(), "index.html");
  EXPECT_EQ(f.mime, "text/html; charset=utf-8");
  f = resolve_static(root_.string(), "/js/app.mjs");
  ASSERT_EQ(f.status, StaticStatus::ok);
  EXPECT_EQ(f.mime, "text/javascript; charset=utf-8");
  f = resolve_static(root_.string(), "/a%20b.css");
  ASSERT_EQ(f.status, StaticStatus::ok);
  EXPECT_EQ(f.mime, "text/css; charset=utf-8");
  EXPECT_EQ(resolve_static(root_.string(), "/js/nope.js").status, StaticStatus::not_found);
  EXPECT_EQ(resolve_static(root_.string(), "/js").status, StaticStatus::not_found);  // a directory
}

TEST_F(StaticRoot, RefusesTraversalHiddenAndOddPaths) {
  for (const char* bad : {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/%2E%2E%2Fsecret.txt",
                          "/..%2fsecret.txt", "/.hidden/x", "/js/..", "/a\\b", "//etc/passwd"})
    EXPECT_EQ(resolve_static(root_.string(), bad).status, StaticStatus::forbidden) << bad;
  for (const char* bad : {"", "js/app.mjs", "/%", "/%zz", "/%00", "/a%2"})
    EXPECT_EQ(resolve_static(root_.string(), bad).status, StaticStatus::bad_request) << bad;
  EXPECT_EQ(resolve_static(root_.string(), "/" + std::string(2000, 'a')).status, StaticStatus::bad_request);
  // A symlink pointing outside the root is refused too.
  EXPECT_EQ(resolve_static(root_.string(), "/link.txt").status, StaticStatus::forbidden);
}

TEST(MimeType, KnownAndUnknown) {
  EXPECT_EQ(mime_type("x.json"), "application/json");
  EXPECT_EQ(mime_type("x.png"), "image/png");
  EXPECT_EQ(mime_type("x.svg"), "image/svg+xml");
  EXPECT_EQ(mime_type("x.wasm"), "application/wasm");
  EXPECT_EQ(mime_type("noext"), "application/octet-stream");
}

TEST(PercentDecode, Decodes) {
  std::string out;
  ASSERT_TRUE(percent_decode("/a%20b%2Fc", out));
  EXPECT_EQ(out, "/a b/c");
  EXPECT_FALSE(percent_decode("%0", out));
  EXPECT_FALSE(percent_decode("%00", out));
}

TEST(Histogram, CumulativeBucketsSumAndCount) {
  Histogram h({0.01, 0.1});
  h.observe(0.005);
  h.observe(0.05);
  h.observe(0.05);
  h.observe(5.0);
  std::string out;
  h.write(out, "x_seconds", "help");
  EXPECT_NE(out.find("# TYPE x_seconds histogram"), std::string::npos);
  EXPECT_NE(out.find("x_seconds_bucket{le=\"0.01\"} 1\n"), std::string::npos) << out;
  EXPECT_NE(out.find("x_seconds_bucket{le=\"0.1\"} 3\n"), std::string::npos) << out;
  EXPECT_NE(out.find("x_seconds_bucket{le=\"+Inf\"} 4\n"), std::string::npos) << out;
  EXPECT_NE(out.find("x_seconds_count 4\n"), std::string::npos) << out;
  EXPECT_NE(out.find("x_seconds_sum 5.105"), std::string::npos) << out;
}

// True when the Prometheus text holds `line` (a sample line or its start).
bool has(const std::string& text, const char* line) {
  return text.find(line) != std::string::npos;
}

TEST(ServerMetrics, PrometheusTextCountsFrames) {
  ServerMetrics m;
  m.frame_sent(1000, 0.02, 0.015, 0.003, 0.025);
  m.frame_sent(500, 0.02, 0.015, 0.003, 0.025);
  m.frame_dropped();
  m.session_opened();
  m.session_rejected("server_full");
  m.cache(0, {4096, 12, 8192, 65536});
  const std::string t = m.prometheus(2, 8);
  for (const char* line :
       {"canopy_sessions 2\n", "canopy_sessions_capacity 8\n", "canopy_frames_sent_total 2\n",
        "canopy_frames_dropped_total 1\n", "canopy_bytes_sent_total 1500\n",
        "canopy_sessions_rejected_full_total 1\n", "canopy_impostor_cache_bytes 4096\n",
        "canopy_impostor_cache_entries 12\n", "canopy_impostor_texture_bytes 8192\n",
        "canopy_impostor_budget_bytes 65536\n", "canopy_encode_seconds_count 2\n"})
    EXPECT_TRUE(has(t, line)) << line;
}

// Two render threads: each reports its own cache and counts its own frames; /metrics shows the
// caches' sums and the frames per thread. A thread number out of range is not counted.
TEST(ServerMetrics, RenderThreadsSumTheirCachesAndCountTheirFrames) {
  ServerMetrics m;
  m.render_threads(2);
  m.cache(0, {4096, 12, 8192, 65536});
  m.cache(1, {1024, 3, 4096, 65536});
  m.cache(0, {2048, 10, 8192, 65536});  // thread 0's newer totals replace its older ones
  m.cache(7, {1, 1, 1, 1});
  ServerMetrics::RenderParts p;
  p.thread = 1;
  m.render_parts(p);
  m.render_parts(p);
  p.thread = 0;
  m.render_parts(p);
  p.thread = 5;
  m.render_parts(p);
  const std::string t = m.prometheus(2, 8);
  for (const char* line :
       {"canopy_impostor_cache_bytes 3072\n", "canopy_impostor_cache_entries 13\n",
        "canopy_impostor_texture_bytes 12288\n", "canopy_impostor_budget_bytes 131072\n",
        "canopy_render_thread_frames_total{thread=\"0\"} 1\n",
        "canopy_render_thread_frames_total{thread=\"1\"} 2\n"})
    EXPECT_TRUE(has(t, line)) << line << t;
  EXPECT_FALSE(has(t, "thread=\"5\"")) << t;
}

TEST(ServerMetrics, RenderPartsObserveOnlyWhatIsKnown) {
  // Two frames: one timed (every part known), one not (no bake or draw time).
  ServerMetrics m;
  ServerMetrics::RenderParts timed{0.001, 0.004, 0.030, 0.0005};
  ServerMetrics::RenderParts untimed;
  untimed.plan_s = 0.002;
  untimed.readback_s = 0.0005;
  untimed.floor_bound = true;
  timed.leading = true;
  timed.scene_quality = 0.9;
  untimed.scene_quality = 0.96;
  timed.impostors = 40;
  timed.pops = 2;
  untimed.impostors = 45;
  untimed.failures = 1;
  m.render_parts(timed);
  m.render_parts(untimed);
  m.latch_waited(0.004);
  const std::string t = m.prometheus(1, 8);
  for (const char* line :
       {"canopy_render_plan_seconds_count 2\n", "canopy_render_readback_seconds_count 2\n",
        "canopy_frames_floor_bound_total 1\n", "canopy_frames_leading_total 1\n",
        "canopy_impostors_shown_total 85\n", "canopy_impostor_failures_total 1\n",
        "canopy_impostor_pops_total 2\n", "canopy_render_bake_seconds_count 1\n",
        "canopy_render_draw_seconds_count 1\n", "canopy_render_draw_seconds_sum 0.03",
        "canopy_render_plan_seconds_sum 0.003", "canopy_render_latch_wait_seconds_count 1\n",
        "canopy_render_latch_wait_seconds_sum 0.004\n", "canopy_render_scene_quality_count 2\n",
        "canopy_render_scene_quality_sum 1.86\n",
        "canopy_render_scene_quality_bucket{le=\"0.9\"} 1\n",
        "canopy_render_scene_quality_bucket{le=\"0.95\"} 1\n",
        "canopy_render_scene_quality_bucket{le=\"0.98\"} 2\n"})
    EXPECT_TRUE(has(t, line)) << line;
}

TEST(ServerMetrics, HeapInUseCountsWhatIsAllocated) {
#if !defined(__GLIBC__) || defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "glibc's own malloc only (a sanitizer's allocator keeps its own books)";
#else
  const std::optional<std::uint64_t> before = heap_in_use_bytes();
  ASSERT_TRUE(before);
  auto block = std::make_unique<std::vector<char> >(std::size_t(24) << 20, 'x');  // 24 MB
  const std::optional<std::uint64_t> during = heap_in_use_bytes();
  block.reset();
  const std::optional<std::uint64_t> after = heap_in_use_bytes();
  ASSERT_TRUE(during && after);
  EXPECT_GE(*during, *before + (std::uint64_t(24) << 20));
  EXPECT_LT(*after, *during - (std::uint64_t(23) << 20)) << "freed, in use no more";
  ServerMetrics m;
  EXPECT_TRUE(has(m.prometheus(0, 1), "canopy_heap_in_use_bytes "));
#endif
}

}  // namespace
