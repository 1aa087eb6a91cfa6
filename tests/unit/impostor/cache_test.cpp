#include "impostor/cache.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <random>

#include "impostor/recording_device.hpp"

namespace canopy::impostor {
namespace {

glm::vec3 yawed(float deg) {
  return {std::sin(glm::radians(deg)), 0.0f, std::cos(glm::radians(deg))};
}

NewEntry entry(glm::vec3 dir, int size_class = 0, std::uint32_t model = 0) {
  NewEntry e;
  e.model = model;
  e.dir_model = dir;
  e.distance = 20.0f;
  e.size_class = size_class;
  return e;
}

// Room for exactly two 32x32 impostors: 2*5462 = 10924 <= 0.0105 MiB = 11010 bytes < 3*5462.
Config two_slot_config() {
  Config c;
  c.cache_mb = 0.0105f;
  return c;
}

TEST(ImpostorCache, SizeClassesAndBytes) {
  const Cache cache;
  ASSERT_EQ(cache.class_count(), 5);  // 32, 64, 128, 256, 512
  EXPECT_EQ(cache.texels_of(0), 32);
  EXPECT_EQ(cache.texels_of(4), 512);
  EXPECT_EQ(cache.bytes_of(0), 5462u);   // (32*32*4*4 + 2)/3: RGBA8 + 1/3 for mipmaps
  EXPECT_EQ(cache.bytes_of(1), 21846u);  // (64*64*16 + 2)/3
  EXPECT_EQ(cache.class_for(20.0f), 0);
  EXPECT_EQ(cache.class_for(33.0f), 1);
  EXPECT_EQ(cache.class_for(5000.0f), 4);
  EXPECT_EQ(cache.budget_bytes(), 64u * 1024u * 1024u);
}

TEST(ImpostorCache, TheBudgetHoldsSixteenOfTheLargestClass) {
  // 512 x 512 costs 1398101 bytes and 256 x 256 349525: 16 of them need 21.3 MiB and 5.3 MiB.
  Config c;
  c.cache_mb = 4.0f;  // below 16 x 256: the largest class used is 128 (16 x 87381 = 1.3 MiB)
  EXPECT_EQ(Cache(c).max_texels(), 128);
  c.cache_mb = 6.0f;
  EXPECT_EQ(Cache(c).max_texels(), 256);
  c.cache_mb = 22.0f;
  EXPECT_EQ(Cache(c).max_texels(), 512);
  c.cache_mb = 4.0f;
  c.min_largest = -1;  // off: every class up to max_texels
  EXPECT_EQ(Cache(c).max_texels(), 512);
  c.min_largest = 0;
  c.cache_mb = 1e-3f;  // smaller than 16 of any class: the smallest is kept
  EXPECT_EQ(Cache(c).class_count(), 1);
  EXPECT_EQ(Cache(c).max_texels(), 32);
}

TEST(ImpostorCache, BestFitQualityByHand) {
  RecordingDevice dev;
  Cache cache;
  const EntryId id = cache.insert(dev, entry(yawed(0)));
  ASSERT_NE(id, kNoEntry);
  EXPECT_EQ(dev.count(RecordingDevice::Op::allocate), 1u);
  // Query 10 degrees off at do = 10 (dr = 20), c = 2, ri* = 20 <= 32 texels:
  // dir 0.5, persp 0.722222, lod 1, res 1, weights 1, 0.5, 1, 0.5:
  // (0.5 + 0.361111 + 1 + 0.5)/3 = 0.787037.
  const FitQuery q{0, yawed(10), 10.0f, 2.0f, 20.0f};
  const Fit f = cache.best_fit(q);
  EXPECT_EQ(f.id, id);
  EXPECT_NEAR(f.quality, 0.787037f, 1e-4f);
  // 25 degrees off is beyond k_dir = 20: no usable fit.
  EXPECT_EQ(cache.best_fit({0, yawed(25), 10.0f, 2.0f, 20.0f}).id, kNoEntry);
  // A query's own angle limit (the planner's failure rule) takes 10 degrees off too, at its
  // usual quality below it.
  FitQuery limited = q;
  limited.max_angle_rad = glm::radians(10.0f);
  EXPECT_EQ(cache.best_fit(limited).id, kNoEntry);
  EXPECT_FLOAT_EQ(cache.quality_of(id, limited), 0.0f);
  limited.max_angle_rad = glm::radians(10.5f);
  EXPECT_NEAR(cache.best_fit(limited).quality, 0.787037f, 1e-4f);
  // Another model never matches.
  EXPECT_EQ(cache.best_fit({1, yawed(0), 20.0f, 2.0f, 20.0f}).id, kNoEntry);
  const CacheStats s = cache.stats();
  EXPECT_EQ(s.hits, 2u);
  EXPECT_EQ(s.misses, 3u);
  EXPECT_EQ(s.entries, 1u);
  EXPECT_EQ(s.bytes, 5462u);
}

TEST(ImpostorCache, UsageTable) {
  RecordingDevice dev;
  Cache cache;  // c1 = 1, c2 = 1, c3 = 0.5, k_hist = 0.5, default usage 4
  const EntryId id = cache.insert(dev, entry(yawed(0)));
  EXPECT_FLOAT_EQ(cache.usage(id), 2.0f);  // 0.5 * n_hist(4)
  cache.touch(id);
  cache.touch(id);
  EXPECT_FLOAT_EQ(cache.usage(id), 4.0f);  // 1*2 + 0.5*4
  cache.end_frame();                       // n_hist = 0.5*4 + 0 = 2, n_last = 2, n_this = 0
  EXPECT_FLOAT_EQ(cache.usage(id), 3.0f);  // 1*2 + 0.5*2
  cache.end_frame();                       // n_hist = 0.5*2 + 2 = 3, n_last = 0
  EXPECT_FLOAT_EQ(cache.usage(id), 1.5f);
}

TEST(ImpostorCache, EvictsLowestUsageNeverProtected) {
  RecordingDevice dev;
  Cache cache(two_slot_config());
  const EntryId a = cache.insert(dev, entry(yawed(0)));
  const EntryId b = cache.insert(dev, entry(yawed(90)));
  ASSERT_NE(a, kNoEntry);
  ASSERT_NE(b, kNoEntry);
  for (int i = 0; i < 3; ++i) cache.touch(a);
  cache.end_frame();  // a: 1*3 + 0.5*2 = 4; b: 0 + 0.5*2 = 1
  const SlotHandle b_slot = cache.get(b)->slot;
  const EntryId c = cache.insert(dev, entry(yawed(180)));
  ASSERT_NE(c, kNoEntry);
  EXPECT_FALSE(cache.valid(b));
  EXPECT_TRUE(cache.valid(a));
  EXPECT_EQ(cache.stats().evictions, 1u);
  EXPECT_EQ(dev.calls.back().op, RecordingDevice::Op::allocate);
  EXPECT_EQ(dev.count(RecordingDevice::Op::release), 1u);
  EXPECT_EQ(dev.live.count(b_slot), 0u);

  cache.end_frame();  // a: n_hist 0.5*2+3 = 4 -> 2; c: n_hist 2 -> 1 (the lowest)
  cache.protect(c);
  const EntryId d = cache.insert(dev, entry(yawed(270)));
  ASSERT_NE(d, kNoEntry);
  EXPECT_TRUE(cache.valid(c)) << "a protected entry was evicted";
  EXPECT_FALSE(cache.valid(a));

  // Everything protected (c by hand, d by insertion this frame): nothing can go.
  cache.protect(c);
  EXPECT_EQ(cache.insert(dev, entry(yawed(45))), kNoEntry);
  EXPECT_TRUE(cache.valid(c));
  EXPECT_TRUE(cache.valid(d));
  EXPECT_EQ(cache.stats().failed_inserts, 1u);
  EXPECT_LE(cache.used_bytes(), cache.budget_bytes());
  EXPECT_EQ(dev.live.size(), cache.size());
}

TEST(ImpostorCache, FallsBackToASmallerSizeClass) {
  RecordingDevice dev;
  Cache cache(two_slot_config());  // 11010 bytes: a 64x64 (21846) never fits
  const EntryId id = cache.insert(dev, entry(yawed(0), 1));
  ASSERT_NE(id, kNoEntry);
  EXPECT_EQ(cache.get(id)->texels, 32);
}

TEST(ImpostorCache, ZeroSizeCacheStoresNothing) {
  RecordingDevice dev;
  Config c;
  c.cache_mb = -1.0f;
  Cache cache(c);
  EXPECT_EQ(cache.budget_bytes(), 0u);
  EXPECT_EQ(cache.insert(dev, entry(yawed(0))), kNoEntry);
  EXPECT_EQ(cache.size(), 0u);
  EXPECT_EQ(dev.count(RecordingDevice::Op::allocate), 0u);
  EXPECT_EQ(cache.best_fit({0, yawed(0), 10.0f, 1.0f, 10.0f}).id, kNoEntry);
}

TEST(ImpostorCache, DeviceOutOfSlotsEvictsAndRetries) {
  RecordingDevice dev;
  dev.slot_limit = 1;
  Cache cache;
  const EntryId a = cache.insert(dev, entry(yawed(0)));
  ASSERT_NE(a, kNoEntry);
  cache.end_frame();
  const EntryId b = cache.insert(dev, entry(yawed(90)));
  ASSERT_NE(b, kNoEntry);
  EXPECT_FALSE(cache.valid(a));
  EXPECT_EQ(dev.live.size(), 1u);
  EXPECT_EQ(dev.bad_releases, 0u);
}

// Budget and device both full. A device that says it has no room for the class (it would have
// to move memory between classes) gets the lowest-usage entry of that same class replaced, even
// when another class holds an entry of lower usage; without the hint the budget rule evicts the
// lowest usage overall.
TEST(ImpostorCache, DeviceWithoutRoomReplacesAnEntryOfTheSameClass) {
  for (bool report_room : {true, false}) {
    RecordingDevice dev;
    dev.slot_limit = 2;
    dev.report_room = report_room;
    Config c;
    c.cache_mb = 45000.0f / 1048576.0f;  // one 32x32 and one 64x64, not one more 64x64
    c.min_largest = -1;                  // (which would otherwise drop the 64x64 class)
    Cache cache(c);
    const EntryId small = cache.insert(dev, entry(yawed(0), 0));
    const EntryId big = cache.insert(dev, entry(yawed(90), 1));
    ASSERT_NE(small, kNoEntry);
    ASSERT_NE(big, kNoEntry);
    cache.end_frame();
    for (int i = 0; i < 3; ++i) cache.touch(big);  // the big one is used, the small one is not
    cache.end_frame();
    ASSERT_GT(cache.usage(big), cache.usage(small));
    const EntryId next = cache.insert(dev, entry(yawed(180), 1));
    ASSERT_NE(next, kNoEntry);
    EXPECT_EQ(cache.valid(small), report_room) << "report_room " << report_room;
    EXPECT_EQ(cache.valid(big), !report_room) << "report_room " << report_room;
    EXPECT_EQ(dev.live.size(), 2u);
    EXPECT_EQ(dev.bad_releases, 0u);
  }
}

TEST(ImpostorCache, EntryCap) {
  RecordingDevice dev;
  Config c;
  c.max_impostors = 3;
  Cache cache(c);
  for (int i = 0; i < 3; ++i)
    ASSERT_NE(cache.insert(dev, entry(yawed(40.0f * static_cast<float>(i)))), kNoEntry);
  cache.end_frame();
  ASSERT_NE(cache.insert(dev, entry(yawed(200))), kNoEntry);
  EXPECT_EQ(cache.size(), 3u);
  EXPECT_EQ(cache.stats().evictions, 1u);
}

// The direction index must find exactly what a scan of every entry finds.
void expect_index_matches_scan(float bin_deg) {
  RecordingDevice dev;
  dev.keep_calls = false;
  Config c;
  c.index_bin_deg = bin_deg;
  Cache cache(c);
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0.0f, 1.0f);
  const auto random_dir = [&] { return glm::normalize(glm::vec3(n(rng), n(rng), n(rng))); };
  for (int i = 0; i < 600; ++i) {
    NewEntry e = entry(random_dir());
    e.distance = 10.0f + static_cast<float>(i % 7);
    ASSERT_NE(cache.insert(dev, e), kNoEntry);
  }
  ASSERT_NE(cache.insert(dev, entry({0, 1, 0})), kNoEntry);  // a pole
  const std::vector<EntryId> all = cache.ids();
  int found = 0;
  for (int i = 0; i < 3000; ++i) {
    glm::vec3 dir = random_dir();
    if (i % 100 == 0) dir = glm::normalize(glm::vec3(0.01f, 1.0f, 0.0f));  // near the pole
    FitQuery q{0, dir, 12.0f, 2.0f, 40.0f};
    if (i % 2 == 1) q.hint = all[static_cast<std::size_t>(i) % all.size()];  // a (random) hint
    if (i % 4 == 3)
      q.hint = cache.best_fit(FitQuery{0, dir, 12.0f, 2.0f, 40.0f}).id;  // a perfect one
    float best = 0.0f;
    for (EntryId id : all) best = std::max(best, cache.quality_of(id, q));
    const Fit f = cache.best_fit(q);
    ASSERT_NEAR(f.quality, best, 1e-6f) << "query " << i;
    found += f.id != kNoEntry;
  }
  EXPECT_GT(found, 2000);  // the test exercises real matches
}

TEST(ImpostorCache, IndexMatchesFullScan) {
  expect_index_matches_scan(0.0f);
}
TEST(ImpostorCache, IndexMatchesFullScanSmallBins) {
  expect_index_matches_scan(7.0f);
}

TEST(ImpostorCache, HintMarginIsHysteresis) {
  RecordingDevice dev;
  Cache cache;
  const EntryId a = cache.insert(dev, entry(yawed(0)));
  const EntryId b = cache.insert(dev, entry(yawed(4)));
  // Query at 3 degrees, do = dr = 20, ri* small: q = (w_dir*(1 - angle/20) + 2)/3.
  // a: 3 degrees -> (0.85 + 2)/3 = 0.95; b: 1 degree -> (0.95 + 2)/3 = 0.983333.
  FitQuery q{0, yawed(3), 20.0f, 2.0f, 20.0f};
  EXPECT_EQ(cache.best_fit(q).id, b);
  q.hint = a;
  EXPECT_EQ(cache.best_fit(q).id, b);  // margin 0: the better one wins
  q.hint_margin = 0.05f;               // 0.983 < 0.95 + 0.05: the hint stays
  const Fit kept = cache.best_fit(q);
  EXPECT_EQ(kept.id, a);
  EXPECT_NEAR(kept.quality, 0.95f, 1e-4f);
  q.hint_margin = 0.03f;  // 0.983 > 0.98: b wins
  EXPECT_EQ(cache.best_fit(q).id, b);
}

TEST(ImpostorCache, LookupCostDoesNotGrowWithTheCache) {
  // Entries spread evenly round the horizon (as trees are seen): the number examined per lookup
  // stays about the same from 100 to 4000 entries, instead of growing like a list scan.
  const auto examined_per_lookup = [](int entries) {
    RecordingDevice dev;
    dev.keep_calls = false;
    Config c;
    c.max_impostors = 10000;
    Cache cache(c);
    for (int i = 0; i < entries; ++i) {
      cache.insert(dev, entry(yawed(360.0f * static_cast<float>(i) / static_cast<float>(entries)),
                              0, static_cast<std::uint32_t>(i % 4)));
    }
    for (int i = 0; i < 1000; ++i) {
      const FitQuery q{static_cast<std::uint32_t>(i % 4), yawed(0.37f * static_cast<float>(i)),
                       20.0f, 2.0f, 20.0f};
      const Fit f = cache.best_fit(q);
      EXPECT_NE(f.id, kNoEntry);
      FitQuery hinted = q;  // what the planner does: last frame's fit as the hint
      hinted.hint = f.id;
      EXPECT_EQ(cache.best_fit(hinted).id, f.id);
    }
    return static_cast<double>(cache.stats().examined) / 2000.0;
  };
  const double small = examined_per_lookup(100);
  const double big = examined_per_lookup(4000);
  // 4000 entries over 4 models: 1000 per model, one per 0.36 degrees. A scan would look at
  // 1000 per lookup; the hinted lookups look at the few within the narrowed window.
  EXPECT_LT(big, 200.0);
  EXPECT_GT(small, 0.0);
}

TEST(ImpostorCache, ClearReleasesEverything) {
  RecordingDevice dev;
  Cache cache;
  for (int i = 0; i < 10; ++i) cache.insert(dev, entry(yawed(30.0f * static_cast<float>(i))));
  cache.clear(dev);
  EXPECT_EQ(cache.size(), 0u);
  EXPECT_EQ(cache.used_bytes(), 0u);
  EXPECT_TRUE(dev.live.empty());
  EXPECT_EQ(dev.bad_releases, 0u);
}

}  // namespace
}  // namespace canopy::impostor
