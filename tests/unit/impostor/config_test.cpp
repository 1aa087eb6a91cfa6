#include "impostor/config.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace canopy::impostor {
namespace {

TEST(ImpostorConfig, ZeroMeansDefault) {
  const Config r = Config{}.resolved();
  EXPECT_FLOAT_EQ(r.wp, 1.0f);
  EXPECT_FLOAT_EQ(r.ws, 0.5f);
  EXPECT_FLOAT_EQ(r.wr, 0.05f);
  EXPECT_FLOAT_EQ(r.k_dir_deg, 20.0f);
  EXPECT_FLOAT_EQ(r.index_bin_deg, 20.0f);  // follows k_dir
  EXPECT_FLOAT_EQ(r.failure_angle_deg, 18.0f);
  EXPECT_EQ(r.failure_frames, 1);
  EXPECT_FLOAT_EQ(r.cache_mb, 64.0f);
  EXPECT_EQ(r.min_texels, 32);
  EXPECT_EQ(r.max_texels, 512);
  EXPECT_EQ(r.min_largest, 16);
  EXPECT_EQ(r.roundrobin_per_frame, 2);
  EXPECT_EQ(r.min_bakes_per_frame, 1);
  EXPECT_FLOAT_EQ(r.transition_ms, 250.0f);
  EXPECT_EQ(r.planner, PlannerKind::gremm);
  EXPECT_FLOAT_EQ(r.cluster_factor, 0.0f) << "cluster impostors are off unless a scene asks";
  EXPECT_FLOAT_EQ(r.spare_true_fraction, 1.0f);
  EXPECT_FLOAT_EQ(r.spare_true_keep, 1.5f);
  EXPECT_FLOAT_EQ(r.all_true_fraction, 0.9f);
  EXPECT_FLOAT_EQ(r.importance_exponent, 0.5f);
  EXPECT_FLOAT_EQ(r.worst_weight, 1.0f);
  EXPECT_EQ(r.planner_threads, 2);
  EXPECT_FLOAT_EQ(r.carry_max_fraction, 0.5f);
  EXPECT_FLOAT_EQ(r.debt_max_fraction, 2.0f);
}

TEST(ImpostorConfig, PlannerThreadsAreOneOrTwo) {
  Config c;
  c.planner_threads = 1;
  EXPECT_EQ(c.resolved().planner_threads, 1);
  c.planner_threads = 8;  // one helper at most
  EXPECT_EQ(c.resolved().planner_threads, 2);
  c.planner_threads = -3;  // not a switch that can be off: the default
  EXPECT_EQ(c.resolved().planner_threads, 2);
  std::string err;
  Config loaded;
  EXPECT_EQ(load_config(nlohmann::json::parse(R"({"planner_threads": 1})"), loaded, err),
            ConfigError::none)
      << err;
  EXPECT_EQ(loaded.resolved().planner_threads, 1);
}

TEST(ImpostorConfig, ClusterFactorIsOffOrAtLeastOneAndAHalf) {
  Config c;
  c.cluster_factor = -2.0f;
  EXPECT_FLOAT_EQ(c.resolved().cluster_factor, 0.0f);
  c.cluster_factor = 4.0f;
  EXPECT_FLOAT_EQ(c.resolved().cluster_factor, 4.0f);
  c.cluster_factor = 1.0f;  // a cluster that close would hold the camera: clamped
  EXPECT_FLOAT_EQ(c.resolved().cluster_factor, 1.5f);
  std::string err;
  Config loaded;
  EXPECT_EQ(load_config(nlohmann::json::parse(R"({"cluster_factor": 1.2})"), loaded, err),
            ConfigError::out_of_range);
  EXPECT_EQ(load_config(nlohmann::json::parse(R"({"cluster_factor": 3})"), loaded, err),
            ConfigError::none) << err;
  EXPECT_FLOAT_EQ(loaded.cluster_factor, 3.0f);
}

TEST(ImpostorConfig, NegativeSwitchesOffOnlyWhereAllowed) {
  Config c;
  c.wr = -1.0f;        // [off]
  c.cache_mb = -1.0f;  // [off]: zero-size cache
  c.wp = -1.0f;        // not [off]: back to default
  const Config r = c.resolved();
  EXPECT_FLOAT_EQ(r.wr, 0.0f);
  EXPECT_FLOAT_EQ(r.cache_mb, 0.0f);
  EXPECT_FLOAT_EQ(r.wp, 1.0f);
  Config spare;
  spare.spare_true_fraction = -1.0f;  // [off]: unspent time is only carried
  spare.spare_true_keep = -1.0f;      // not [off]
  EXPECT_FLOAT_EQ(spare.resolved().spare_true_fraction, 0.0f);
  EXPECT_FLOAT_EQ(spare.resolved().spare_true_keep, 1.5f);
  Config fail;
  fail.failure_frames = -1;  // [off]: the thesis's rule, such impostors shown frame after frame
  EXPECT_EQ(fail.resolved().failure_frames, 0);
  Config all;
  all.all_true_fraction = -1.0f;  // [off]: the view is never drawn all true for fitting
  EXPECT_FLOAT_EQ(all.resolved().all_true_fraction, 0.0f);
  Config rank;
  rank.importance_exponent = 1.0f;  // the thesis's benefit; no "off", and kept in its range
  EXPECT_FLOAT_EQ(rank.resolved().importance_exponent, 1.0f);
  rank.importance_exponent = -1.0f;
  EXPECT_FLOAT_EQ(rank.resolved().importance_exponent, 0.5f);
  rank.importance_exponent = 100.0f;
  EXPECT_FLOAT_EQ(rank.resolved().importance_exponent, 4.0f);
  rank.worst_weight = -1.0f;  // [off]: the thesis's rank and candidates
  EXPECT_FLOAT_EQ(rank.resolved().worst_weight, 0.0f);
  rank.worst_weight = 1e6f;
  EXPECT_FLOAT_EQ(rank.resolved().worst_weight, 100.0f);
  Config debt;
  debt.debt_max_fraction = -1.0f;  // [off]: debt bounded like the savings
  EXPECT_FLOAT_EQ(debt.resolved().debt_max_fraction, 0.0f);
}

TEST(ImpostorConfig, ResolvedClampsAndRoundsTexels) {
  Config c;
  c.k_hist = 5.0f;
  c.min_texels = 100;  // -> 128
  c.max_texels = 64;   // below min -> min
  const Config r = c.resolved();
  EXPECT_LT(r.k_hist, 1.0f);
  EXPECT_EQ(r.min_texels, 128);
  EXPECT_EQ(r.max_texels, 128);
}

TEST(ImpostorConfig, LoadsKnownKeys) {
  Config c;
  std::string err;
  const auto j = nlohmann::json::parse(
      R"({"cache_mb": 32, "planner": "roundrobin", "k_dir_deg": 15, "max_impostors": 100,
          "wr": -1, "ignore_overhead": true})");
  ASSERT_EQ(load_config(j, c, err), ConfigError::none) << err;
  EXPECT_FLOAT_EQ(c.cache_mb, 32.0f);
  EXPECT_EQ(c.planner, PlannerKind::roundrobin);
  EXPECT_FLOAT_EQ(c.k_dir_deg, 15.0f);
  EXPECT_EQ(c.max_impostors, 100);
  EXPECT_TRUE(c.ignore_overhead);
  EXPECT_FLOAT_EQ(c.resolved().wr, 0.0f);
}

TEST(ImpostorConfig, RejectsBadInputWithNamedCodes) {
  std::string err;
  Config c;
  c.cache_mb = 7.0f;
  EXPECT_EQ(load_config(nlohmann::json::array(), c, err), ConfigError::not_an_object);
  EXPECT_EQ(load_config(nlohmann::json{{"cache_mbb", 1}}, c, err), ConfigError::unknown_key);
  EXPECT_NE(err.find("cache_mbb"), std::string::npos);
  EXPECT_EQ(load_config(nlohmann::json{{"cache_mb", "big"}}, c, err), ConfigError::wrong_type);
  EXPECT_EQ(load_config(nlohmann::json{{"max_impostors", 1.5}}, c, err), ConfigError::wrong_type);
  EXPECT_EQ(load_config(nlohmann::json{{"k_hist", 2}}, c, err), ConfigError::out_of_range);
  EXPECT_EQ(load_config(nlohmann::json{{"wp", -1}}, c, err),
            ConfigError::out_of_range);  // not [off]
  EXPECT_EQ(load_config(nlohmann::json{{"max_texels", 300}}, c, err), ConfigError::out_of_range);
  EXPECT_EQ(load_config(nlohmann::json{{"planner", "magic"}}, c, err), ConfigError::out_of_range);
  EXPECT_EQ(load_config(nlohmann::json{{"ignore_overhead", 1}}, c, err), ConfigError::wrong_type);
  // A failed load leaves the struct unchanged, even if earlier keys were fine.
  EXPECT_EQ(load_config(nlohmann::json{{"cache_mb", 1}, {"zzz", 1}}, c, err),
            ConfigError::unknown_key);
  EXPECT_FLOAT_EQ(c.cache_mb, 7.0f);
}

TEST(ImpostorConfig, JsonRoundTrip) {
  Config c;
  c.cache_mb = 12.0f;
  c.planner = PlannerKind::threshold;
  const auto j = config_to_json(c.resolved());
  Config back;
  std::string err;
  ASSERT_EQ(load_config(j, back, err), ConfigError::none) << err;
  EXPECT_FLOAT_EQ(back.cache_mb, 12.0f);
  EXPECT_EQ(back.planner, PlannerKind::threshold);
  EXPECT_FLOAT_EQ(back.resolved().c3, 0.5f);
}

}  // namespace
}  // namespace canopy::impostor
