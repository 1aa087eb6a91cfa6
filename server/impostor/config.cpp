#include "impostor/config.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string_view>
#include <variant>
#include <vector>

namespace canopy::impostor {
namespace {

// One numeric field: where it lives, its default, whether a negative value means "off", and
// the range its resolved value must lie in (JSON values outside [lo, hi] are rejected, except
// 0 = default and, for [off] fields, negatives).
struct Field {
  std::string_view key;
  std::variant<float Config::*, int Config::*> member;
  double def;
  bool can_be_off;
  double lo;
  double hi;
};

constexpr double kBig = 1e9;

const std::vector<Field>& fields() {
  static const std::vector<Field> table{
      {"wp", &Config::wp, 1.0, false, 0.0, kBig},
      {"ws", &Config::ws, 0.5, true, 0.0, kBig},
      {"wr", &Config::wr, 0.05, true, 0.0, kBig},
      {"ks", &Config::ks, 1.0, false, 0.0, kBig},
      {"kf", &Config::kf, 0.5, true, 0.0, kBig},
      {"kc", &Config::kc, 0.5, true, 0.0, kBig},
      {"dead_reckoning_k", &Config::dead_reckoning_k, 4.0, true, 0.0, 1000.0},
      {"seed", &Config::seed, 1.0, false, 1.0, 2147483647.0},
      {"cost_ema_k", &Config::cost_ema_k, 0.2, false, 1e-6, 1.0},
      {"initial_bake_ms", &Config::initial_bake_ms, 2.0, false, 1e-6, 1e6},
      {"initial_true_ms", &Config::initial_true_ms, 1.0, false, 1e-6, 1e6},
      {"initial_quad_ms", &Config::initial_quad_ms, 0.002, false, 1e-9, 1e6},
      {"w_dir", &Config::w_dir, 1.0, false, 0.0, kBig},
      {"w_persp", &Config::w_persp, 0.5, true, 0.0, kBig},
      {"w_lod", &Config::w_lod, 1.0, true, 0.0, kBig},
      {"w_res", &Config::w_res, 0.5, true, 0.0, kBig},
      {"k_dir_deg", &Config::k_dir_deg, 20.0, false, 0.1, 180.0},
      {"k_persp", &Config::k_persp, 1.0, false, 1e-6, 1e6},
      {"cmin", &Config::cmin, 0.25, true, 0.0, kBig},
      {"cmax", &Config::cmax, 0.25, true, 0.0, kBig},
      {"cmean", &Config::cmean, 1.0, false, 0.0, kBig},
      {"lod_quality_step", &Config::lod_quality_step, 0.7, false, 1e-3, 1.0},
      {"k_lod_px", &Config::k_lod_px, 128.0, true, 1e-3, 1e9},
      {"critical_threshold", &Config::critical_threshold, 0.7, false, 1e-6, 1.0},
      {"critical_distance_factor", &Config::critical_distance_factor, 1.25, false, 1.0, 1000.0},
      {"near_true_factor", &Config::near_true_factor, 1.6, true, 1.0, 1000.0},
      {"cluster_factor", &Config::cluster_factor, 0.0, true, 1.5, 1000.0},
      {"c1", &Config::c1, 1.0, false, 0.0, kBig},
      {"c2", &Config::c2, 1.0, true, 0.0, kBig},
      {"c3", &Config::c3, 0.5, true, 0.0, kBig},
      {"k_hist", &Config::k_hist, 0.5, false, 1e-6, 0.999999},
      {"default_usage", &Config::default_usage, 4.0, true, 0.0, kBig},
      {"cache_mb", &Config::cache_mb, 64.0, true, 0.0, 1e6},
      {"min_texels", &Config::min_texels, 32.0, false, 1.0, 8192.0},
      {"max_texels", &Config::max_texels, 512.0, false, 1.0, 8192.0},
      {"max_impostors", &Config::max_impostors, 4096.0, false, 1.0, 1 << 22},
      {"min_largest", &Config::min_largest, 16.0, true, 0.0, 1 << 22},
      {"index_bin_deg", &Config::index_bin_deg, 0.0, false, 1.0, 90.0},
      {"importance_exponent", &Config::importance_exponent, 0.5, false, 0.01, 4.0},
      {"worst_weight", &Config::worst_weight, 1.0, true, 0.0, 100.0},
      {"lead_max_ms", &Config::lead_max_ms, 500.0, true, 0.0, 1e5},
      {"lead_quality", &Config::lead_quality, 0.95, false, 0.5, 1.0},
      {"failure_frames", &Config::failure_frames, 1.0, true, 0.0, 1000.0},
      {"carry_max_fraction", &Config::carry_max_fraction, 0.5, true, 0.0, 100.0},
      {"debt_max_fraction", &Config::debt_max_fraction, 2.0, true, 0.0, 100.0},
      {"min_bakes_per_frame", &Config::min_bakes_per_frame, 1.0, true, 0.0, 1024.0},
      {"forced_min_gain", &Config::forced_min_gain, 0.25, true, 0.0, 1.0},
      {"min_bake_fraction", &Config::min_bake_fraction, 0.25, true, 0.0, 10.0},
      {"max_bakes_per_frame", &Config::max_bakes_per_frame, 64.0, false, 1.0, 1 << 20},
      {"spare_true_fraction", &Config::spare_true_fraction, 1.0, true, 0.0, 1.0},
      {"spare_true_keep", &Config::spare_true_keep, 1.5, false, 1.0, 100.0},
      {"all_true_fraction", &Config::all_true_fraction, 0.9, true, 0.0, 1.0},
      {"roundrobin_per_frame", &Config::roundrobin_per_frame, 2.0, false, 1.0, 1 << 20},
      {"threshold_error", &Config::threshold_error, 0.25, false, 1e-6, 1.0},
      {"overhead_ema_k", &Config::overhead_ema_k, 0.2, false, 1e-6, 1.0},
      {"planner_threads", &Config::planner_threads, 2.0, false, 1.0, 2.0},
      {"transition_ms", &Config::transition_ms, 250.0, true, 0.0, 1e6},
      {"failure_angle_deg", &Config::failure_angle_deg, 18.0, false, 1e-3, 180.0},
  };
  return table;
}

bool is_pow2(int v) {
  return v > 0 && (v & (v - 1)) == 0;
}

int round_pow2(int v) {
  int p = 1;
  while (p < v && p < (1 << 14)) p <<= 1;
  return p;
}

double resolve_value(const Field& f, double v) {
  if (!std::isfinite(v) || v == 0.0) v = f.def;
  if (v < 0.0) v = f.can_be_off ? 0.0 : f.def;
  if (v == 0.0 && (f.can_be_off || f.def == 0.0)) return 0.0;
  return std::clamp(v, f.lo, f.hi);
}

double get(const Config& c, const Field& f) {
  if (auto p = std::get_if<float Config::*>(&f.member)) return static_cast<double>(c.**p);
  return static_cast<double>(c.*std::get<int Config::*>(f.member));
}

void set(Config& c, const Field& f, double v) {
  if (auto p = std::get_if<float Config::*>(&f.member)) {
    c.** p = static_cast<float>(v);
  } else {
    c.*std::get<int Config::*>(f.member) = static_cast<int>(std::lround(v));
  }
}

bool is_int_field(const Field& f) {
  return std::holds_alternative<int Config::*>(f.member);
}

const Field* find_field(std::string_view key) {
  for (const Field& f : fields()) {
    if (f.key == key) return &f;
  }
  return nullptr;
}

ConfigError fail(std::string& error, ConfigError code, const std::string& msg) {
  error = msg;
  return code;
}

ConfigError load_planner(const nlohmann::json& v, Config& c, std::string& error) {
  if (!v.is_string()) {
    return fail(error, ConfigError::wrong_type, "key 'planner': expected a string");
  }
  const auto s = v.get<std::string>();
  if (s == "gremm") {
    c.planner = PlannerKind::gremm;
  } else if (s == "threshold") {
    c.planner = PlannerKind::threshold;
  } else if (s == "roundrobin") {
    c.planner = PlannerKind::roundrobin;
  } else {
    return fail(error, ConfigError::out_of_range,
                "key 'planner': '" + s + "' is not one of gremm, threshold, roundrobin");
  }
  return ConfigError::none;
}

ConfigError load_number(const Field& f, const nlohmann::json& v, Config& c, std::string& error) {
  const std::string key(f.key);
  if (!v.is_number())
    return fail(error, ConfigError::wrong_type, "key '" + key + "': expected a number");
  const double x = v.get<double>();
  if (is_int_field(f) && !v.is_number_integer()) {
    return fail(error, ConfigError::wrong_type, "key '" + key + "': expected an integer");
  }
  const bool special = x == 0.0 || (x < 0.0 && f.can_be_off);
  if (!std::isfinite(x) || (!special && (x < f.lo || x > f.hi))) {
    return fail(error, ConfigError::out_of_range,
                "key '" + key + "': " + v.dump() + " is outside [" + nlohmann::json(f.lo).dump() +
                    ", " + nlohmann::json(f.hi).dump() + "]" +
                    (f.can_be_off ? " (negative = off)" : ""));
  }
  if (key.ends_with("_texels") && x > 0.0 && !is_pow2(static_cast<int>(x))) {
    return fail(error, ConfigError::out_of_range, "key '" + key + "': must be a power of two");
  }
  set(c, f, x);
  return ConfigError::none;
}

}  // namespace

Config Config::resolved() const {
  if (is_resolved) return *this;
  Config r = *this;
  r.is_resolved = true;
  for (const Field& f : fields()) {
    set(r, f, resolve_value(f, get(*this, f)));
  }
  if (r.index_bin_deg <= 0.0f) r.index_bin_deg = std::clamp(r.k_dir_deg, 1.0f, 90.0f);
  r.min_texels = round_pow2(r.min_texels);
  r.max_texels = std::max(round_pow2(r.max_texels), r.min_texels);
  if (r.cmin + r.cmax + r.cmean <= 0.0f) r.cmean = 1.0f;
  return r;
}

const char* config_error_name(ConfigError e) {
  switch (e) {
    case ConfigError::none:
      return "ok";
    case ConfigError::not_an_object:
      return "impostor config must be a JSON object";
    case ConfigError::unknown_key:
      return "unknown impostor config key";
    case ConfigError::wrong_type:
      return "impostor config value has the wrong type";
    case ConfigError::out_of_range:
      return "impostor config value out of range";
  }
  return "unknown error";
}

ConfigError load_config(const nlohmann::json& j, Config& out, std::string& error) {
  if (!j.is_object())
    return fail(error, ConfigError::not_an_object, config_error_name(ConfigError::not_an_object));
  Config c = out;
  for (const auto& [key, value] : j.items()) {
    ConfigError e = ConfigError::none;
    if (key == "planner") {
      e = load_planner(value, c, error);
    } else if (key == "ignore_overhead") {
      if (!value.is_boolean())
        return fail(error, ConfigError::wrong_type, "key 'ignore_overhead': expected a boolean");
      c.ignore_overhead = value.get<bool>();
    } else if (const Field* f = find_field(key)) {
      e = load_number(*f, value, c, error);
    } else {
      return fail(error, ConfigError::unknown_key, "unknown key '" + key + "' in impostor config");
    }
    if (e != ConfigError::none) return e;
  }
  out = c;
  return ConfigError::none;
}

nlohmann::json config_to_json(const Config& c) {
  nlohmann::json j = nlohmann::json::object();
  for (const Field& f : fields()) {
    if (is_int_field(f)) {
      j[std::string(f.key)] = static_cast<int>(get(c, f));
    } else {
      j[std::string(f.key)] = get(c, f);
    }
  }
  static constexpr const char* names[] = {"gremm", "threshold", "roundrobin"};
  j["planner"] = names[static_cast<int>(c.planner)];
  j["ignore_overhead"] = c.ignore_overhead;
  return j;
}

}  // namespace canopy::impostor
