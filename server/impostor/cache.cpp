#include "impostor/cache.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <limits>

#include "impostor/geometry.hpp"
#include "impostor/quality.hpp"

namespace canopy::impostor {
namespace {

constexpr std::uint32_t kMaxModels = 1u << 20;

// Monotonic, trig-free stand-in for atan2(y, x) in [0, 4) ("diamond angle").
float diamond(float y, float x) {
  const float s = std::abs(x) + std::abs(y);
  if (!(s > 0.0f)) return 0.0f;
  if (y >= 0.0f) return x >= 0.0f ? y / s : 1.0f - x / s;
  return x < 0.0f ? 2.0f - y / s : 3.0f + x / s;
}

}  // namespace

Cache::Cache(const Config& cfg) : cfg_(cfg.resolved()) {
  k_rad_ = glm::radians(cfg_.k_dir_deg);
  inv_k_rad_ = 1.0f / k_rad_;
  cos_k_ = std::cos(k_rad_);
  inv_k_persp_ = 1.0f / cfg_.k_persp;
  const float wsum = cfg_.w_dir + cfg_.w_persp + cfg_.w_lod + cfg_.w_res;
  w_dir_ = cfg_.w_dir / wsum;
  w_persp_ = cfg_.w_persp / wsum;
  w_lod_ = cfg_.w_lod / wsum;
  w_res_ = cfg_.w_res / wsum;
  base_max_ = w_persp_ + w_lod_ + w_res_;
  for (int t = cfg_.min_texels; t <= cfg_.max_texels; t *= 2) class_texels_.push_back(t);
  const double mb = static_cast<double>(cfg_.cache_mb);
  budget_ = static_cast<std::uint64_t>(std::max(mb, 0.0) * 1024.0 * 1024.0);
  // The budget holds at least min_largest impostors of the largest class (config.hpp).
  const auto min_largest = static_cast<std::uint64_t>(std::max(cfg_.min_largest, 0));
  while (class_texels_.size() > 1 && bytes_of(class_count() - 1) * min_largest > budget_)
    class_texels_.pop_back();
  const float bin = std::clamp(cfg_.index_bin_deg, 1.0f, 90.0f);
  el_bins_ = std::max(1, static_cast<int>(std::ceil(180.0f / bin)));
  az_bins_ = std::max(1, static_cast<int>(std::ceil(360.0f / bin)));
  sin_k_ = std::sin(k_rad_);
  for (int i = 0; i <= kWindowSteps; ++i) {
    const float a = k_rad_ * static_cast<float>(i) / static_cast<float>(kWindowSteps);
    window_cos_[static_cast<std::size_t>(i)] = std::cos(a);
    window_sin_[static_cast<std::size_t>(i)] = std::sin(a);
  }
}

int Cache::texels_of(int size_class) const {
  return class_texels_[static_cast<std::size_t>(std::clamp(size_class, 0, class_count() - 1))];
}

std::uint64_t Cache::bytes_of(int size_class) const {
  const auto t = static_cast<std::uint64_t>(texels_of(size_class));
  return (t * t * 4u * 4u + 2u) / 3u;  // RGBA8 with a full mip chain (4/3)
}

int Cache::class_for(float ri_star) const {
  for (int i = 0; i < class_count(); ++i) {
    if (static_cast<float>(class_texels_[static_cast<std::size_t>(i)]) >= ri_star) return i;
  }
  return class_count() - 1;
}

EntryId Cache::make_id(std::uint32_t index) const {
  return (slots_[index].generation << kIndexBits) | index;
}

// Bins: latitude bands uniform in y = sin(elevation) (equal area), longitude sectors uniform in
// the diamond angle of (x, z). Both are monotonic in the true angles, so a query's angular
// window maps to a contiguous range of bands and a (wrapping) range of sectors, without trig.
int Cache::band_of(float y) const {
  return std::clamp(static_cast<int>((y + 1.0f) * 0.5f * static_cast<float>(el_bins_)), 0,
                    el_bins_ - 1);
}

int Cache::sector_of(float x, float z) const {
  return std::clamp(static_cast<int>(diamond(x, z) * 0.25f * static_cast<float>(az_bins_)), 0,
                    az_bins_ - 1);
}

std::uint32_t Cache::bin_of(glm::vec3 dir) const {
  return static_cast<std::uint32_t>(band_of(dir.y) * az_bins_ + sector_of(dir.x, dir.z));
}

template <typename F>
void Cache::for_each_candidate(const FitQuery& q, float cos_k, float sin_k, F&& f) const {
  const ModelIndex& mi = models_[q.model];
  // Below this horizontal length (cos elevation) the window reaches within 1 degree of a pole.
  constexpr float kCos1 = 0.99984770f, kSin1 = 0.01745241f;
  const float polar_cos = sin_k * kCos1 + cos_k * kSin1;  // sin(k + 1 degree)
  const float y = std::clamp(q.vo.y, -1.0f, 1.0f);
  const float ch = std::sqrt(std::max(0.0f, 1.0f - y * y));  // cos(elevation)
  // sin(el -/+ k), or the pole itself once the window reaches over it.
  const float y_lo = (y < 0.0f && ch <= sin_k) ? -1.0f : y * cos_k - ch * sin_k;
  const float y_hi = (y > 0.0f && ch <= sin_k) ? 1.0f : y * cos_k + ch * sin_k;
  const int b0 = band_of(y_lo);
  const int b1 = band_of(y_hi);
  int a0 = 0;
  int count = az_bins_;
  if (ch > polar_cos && cos_k > 0.0f) {
    // Largest azimuth difference of a direction within k of vo: asin(sin k / cos el).
    const float inv_ch = 1.0f / ch;
    const float s = sin_k * inv_ch;
    const float c = std::sqrt(std::max(0.0f, 1.0f - s * s));
    const float hx = q.vo.x * inv_ch;
    const float hz = q.vo.z * inv_ch;
    // Rotate the horizontal direction by -/+ daz (in the same (x, z) order as diamond()).
    const int lo = sector_of(hx * c - hz * s, hz * c + hx * s);
    const int hi = sector_of(hx * c + hz * s, hz * c - hx * s);
    // (hi - lo) mod az_bins_, + 1, without an integer division (both are in [0, az_bins_)).
    count = hi - lo < 0 ? hi - lo + az_bins_ + 1 : hi - lo + 1;
    a0 = lo;
    if (count > az_bins_) count = az_bins_;
  }
  if (az_bins_ <= 64) {  // occupancy bitmasks: visit only non-empty bins of the window
    const std::uint64_t run = count >= 64 ? ~0ull : (1ull << count) - 1;
    std::uint64_t window = a0 == 0 ? run : (run << a0) | (run >> (az_bins_ - a0));
    if (az_bins_ < 64) window &= (1ull << az_bins_) - 1;
    for (int b = b0; b <= b1; ++b) {
      std::uint64_t bits = mi.band_mask[static_cast<std::size_t>(b)] & window;
      const std::size_t row = static_cast<std::size_t>(b * az_bins_);
      while (bits) {
        const int a = std::countr_zero(bits);
        bits &= bits - 1;
        for (std::uint32_t index : mi.bins[row + static_cast<std::size_t>(a)]) f(index);
      }
    }
    return;
  }
  for (int b = b0; b <= b1; ++b) {
    const std::size_t row = static_cast<std::size_t>(b * az_bins_);
    for (int i = 0, a = a0; i < count; ++i, a = a + 1 == az_bins_ ? 0 : a + 1) {
      for (std::uint32_t index : mi.bins[row + static_cast<std::size_t>(a)]) f(index);
    }
  }
}

inline Cache::Prepared Cache::prepare(const FitQuery& q) const {
  Prepared p;
  p.c = std::max(q.c, 0.0f);
  p.c_lo = p.c * (1.0f + 1e-4f);
  p.persp_ok = std::isfinite(q.distance) && q.distance > p.c_lo;
  p.p_o = p.persp_ok && p.c > 0.0f ? q.distance * p.c / (q.distance - p.c) : 0.0f;
  return p;
}

// Equation 5.8 over 5.9/5.12/5.14/5.18, written out for speed; agrees with object_quality()
// (the LOD aspect in its on-screen form, gamma_lod(quality, ri*, k_lod_px)).
inline float Cache::base_quality(const CacheEntry& e, const FitQuery& q, const Prepared& p) const {
  float persp = 0.0f;
  if (p.persp_ok && e.distance > p.c_lo) {
    const float err = p.c > 0.0f ? std::abs(p.p_o - e.distance * p.c / (e.distance - p.c)) : 0.0f;
    persp = err < cfg_.k_persp ? 1.0f - err * inv_k_persp_ : 0.0f;
  }
  const float t = static_cast<float>(e.texels);
  float res = 1.0f;
  if (t < q.ri_star && t < static_cast<float>(max_texels())) {
    // Only here (rare: the entry is smaller than needed) is 1/ri* wanted, so not in prepare().
    const float inv_ri_star = q.ri_star > 0.0f ? 1.0f / q.ri_star : 0.0f;
    res = (t * inv_ri_star) * (t * inv_ri_star);
  }
  return w_persp_ * persp + w_lod_ * gamma_lod(e.lod_quality, q.ri_star, cfg_.k_lod_px) +
         w_res_ * res;
}

inline float Cache::evaluate(const CacheEntry& e, const FitQuery& q, const Prepared& p,
                             float to_beat) const {
  const float dot = glm::dot(q.vo, e.dir_model);
  if (!(dot > cos_k_) || !(dot > 0.0f)) return 0.0f;  // outside k_dir: gamma_dir = 0, unusable
  const float base = base_quality(e, q, p);
  if (base + w_dir_ <= to_beat) return 0.0f;  // even a perfect direction would not beat it
  const float a = view_angle(q.vo, e.dir_model);
  if (!(a < q.max_angle_rad)) return 0.0f;
  const float dir = a < k_rad_ ? 1.0f - a * inv_k_rad_ : 0.0f;
  return std::clamp(base + w_dir_ * dir, 0.0f, 1.0f);
}

Fit Cache::best_fit(const FitQuery& q) const {
  LookupTally t;
  const Fit f = best_fit(q, t);
  add_lookups(t);
  return f;
}

void Cache::add_lookups(const LookupTally& t) const {  // stats_ is mutable: lookups are const
  stats_.hits += t.hits;
  stats_.misses += t.misses;
  stats_.examined += t.examined;
}

Fit Cache::best_fit(const FitQuery& q, LookupTally& tally) const {
  Fit best;
  if (q.model < models_.size() && models_[q.model].count > 0) {
    const Prepared p = prepare(q);
    // Start from the hint (usually last frame's fit): once `best` is known, only entries
    // within a smaller angle can beat it, which shrinks the window of bins to visit.
    // Another entry must beat `bar`: the hint's quality plus its margin (hysteresis), then
    // the best found so far.
    float bar = 0.0f;
    if (const Slot* h = slot_of(q.hint); h && h->e.model == q.model) {
      const float quality = evaluate(h->e, q, p, 0.0f);
      if (quality > 0.0f) {
        best = Fit{q.hint, quality};
        bar = quality + std::max(q.hint_margin, 0.0f);
      }
    }
    float cos_w = cos_k_;
    float sin_w = sin_k_;
    float min_dot = cos_k_;
    const auto narrow = [&] {
      // q > best needs base + w_dir*(1 - a/k) > best with base <= base_max: a < k*(1 - need).
      // The window is rounded up to the next table step, so it never misses a candidate.
      const float need = (bar - base_max_) / w_dir_;
      if (need <= 0.0f) return;
      const float steps = std::max(0.0f, 1.0f - need) * static_cast<float>(kWindowSteps);
      const auto i =
          std::min(static_cast<std::size_t>(steps) + 1, static_cast<std::size_t>(kWindowSteps));
      cos_w = window_cos_[i];
      sin_w = window_sin_[i];
      min_dot = std::max(cos_w - 1e-6f, cos_k_);
    };
    if (best.id != kNoEntry) narrow();
    std::uint64_t examined = 0;
    for_each_candidate(q, cos_w, sin_w, [&](std::uint32_t index) {
      const CacheEntry& e = slots_[index].e;
      ++examined;
      if (!(glm::dot(q.vo, e.dir_model) > min_dot)) return;
      const float quality = evaluate(e, q, p, bar);
      if (quality > bar) {
        best = Fit{make_id(index), quality};
        bar = quality;
        narrow();
      }
    });
    tally.examined += examined;
  }
  if (best.id == kNoEntry) {
    ++tally.misses;
  } else {
    ++tally.hits;
  }
  return best;
}

float Cache::quality_of(EntryId id, const FitQuery& q) const {
  const Slot* s = slot_of(id);
  return s ? quality_of(s->e, q) : 0.0f;
}

float Cache::quality_of(const CacheEntry& e, const FitQuery& q) const {
  return e.model == q.model ? evaluate(e, q, prepare(q), 0.0f) : 0.0f;
}

Cache::ModelIndex& Cache::model_index(std::uint32_t model) {
  if (model >= models_.size()) models_.resize(model + 1);
  ModelIndex& mi = models_[model];
  if (mi.bins.empty()) {
    mi.bins.resize(static_cast<std::size_t>(el_bins_ * az_bins_));
    mi.band_mask.assign(static_cast<std::size_t>(el_bins_), 0);
  }
  return mi;
}

float Cache::usage_of(const Slot& s) const {
  return cfg_.c1 * s.e.n_this + cfg_.c2 * s.e.n_last + cfg_.c3 * s.e.n_hist;
}

float Cache::usage(EntryId id) const {
  const Slot* s = slot_of(id);
  return s ? usage_of(*s) : 0.0f;
}

void Cache::end_frame() {
  for (Slot& s : slots_) {
    if (!s.live) continue;
    s.e.n_hist = cfg_.k_hist * s.e.n_hist + s.e.n_last;
    s.e.n_last = s.e.n_this;
    s.e.n_this = 0.0f;
  }
  ++frame_;
}

void Cache::remove(Device& dev, std::uint32_t index) {
  Slot& s = slots_[index];
  ModelIndex& mi = models_[s.e.model];
  --mi.count;
  auto& bin = mi.bins[s.bin];
  const std::uint32_t moved = bin.back();
  bin[s.bin_pos] = moved;
  slots_[moved].bin_pos = s.bin_pos;
  bin.pop_back();
  if (bin.empty() && az_bins_ <= 64) {
    mi.band_mask[s.bin / static_cast<std::uint32_t>(az_bins_)] &=
        ~(1ull << (s.bin % static_cast<std::uint32_t>(az_bins_)));
  }
  dev.release(s.e.slot);
  used_ -= bytes_of(s.e.size_class);
  s.live = false;
  s.generation = (s.generation + 1) & 0xFFu;
  --live_count_;
  free_.push_back(index);
}

bool Cache::evict_one(Device& dev, int only_class) {
  std::uint32_t victim = 0xFFFFFFFFu;
  float lowest = std::numeric_limits<float>::max();
  std::uint64_t oldest = std::numeric_limits<std::uint64_t>::max();
  for (std::uint32_t i = 0; i < slots_.size(); ++i) {
    const Slot& s = slots_[i];
    if (!s.live || s.protected_frame == frame_ + 1) continue;
    if (only_class >= 0 && s.e.size_class != only_class) continue;
    const float u = usage_of(s);
    if (u < lowest || (u == lowest && s.e.baked_frame < oldest)) {
      lowest = u;
      oldest = s.e.baked_frame;
      victim = i;
    }
  }
  if (victim == 0xFFFFFFFFu) return false;
  remove(dev, victim);
  ++stats_.evictions;
  return true;
}

int Cache::feasible_class(int wanted, std::uint64_t evictable, std::size_t evictable_n) const {
  const auto cap = static_cast<std::size_t>(cfg_.max_impostors);
  const bool room_for_one = live_count_ < cap || evictable_n > 0;
  if (!room_for_one) return -1;
  for (int c = std::clamp(wanted, 0, class_count() - 1); c >= 0; --c) {
    if (used_ - evictable + bytes_of(c) <= budget_) return c;
  }
  return -1;
}

std::uint32_t Cache::take_index() {
  if (!free_.empty()) {
    const std::uint32_t i = free_.back();
    free_.pop_back();
    return i;
  }
  slots_.emplace_back();
  return static_cast<std::uint32_t>(slots_.size() - 1);
}

EntryId Cache::insert(Device& dev, const NewEntry& ne) {
  if (ne.model >= kMaxModels) {
    ++stats_.failed_inserts;
    return kNoEntry;
  }
  std::uint64_t evictable = 0;
  std::size_t evictable_n = 0;
  for (const Slot& s : slots_) {
    if (s.live && s.protected_frame != frame_ + 1) {
      evictable += bytes_of(s.e.size_class);
      ++evictable_n;
    }
  }
  const int cls = feasible_class(ne.size_class, evictable, evictable_n);
  if (cls < 0) {
    ++stats_.failed_inserts;
    return kNoEntry;
  }
  const auto cap = static_cast<std::size_t>(cfg_.max_impostors);
  const SlotSpec spec{cls, texels_of(cls), bytes_of(cls)};
  // A device with no free slot of this class: replace the lowest-usage entry of the same class,
  // whose slot it reuses at once (other classes' slots may be too small or not merge).
  if (!dev.has_room(spec)) evict_one(dev, cls);
  while (used_ + bytes_of(cls) > budget_ || live_count_ >= cap) {
    if (!evict_one(dev)) break;  // cannot happen after feasible_class, but never loop forever
  }
  SlotHandle handle = dev.allocate(spec);
  // The device is full: free a slot of the same class first (the device reuses it at once),
  // then any (a device that pools memory across classes may merge them into room).
  while (handle == kNoSlot && (evict_one(dev, cls) || evict_one(dev))) handle = dev.allocate(spec);
  if (handle == kNoSlot || used_ + bytes_of(cls) > budget_ || live_count_ >= cap) {
    if (handle != kNoSlot) dev.release(handle);
    ++stats_.failed_inserts;
    return kNoEntry;
  }
  const std::uint32_t index = take_index();
  Slot& s = slots_[index];
  s.live = true;
  s.protected_frame = frame_ + 1;
  s.e = CacheEntry{};
  s.e.model = ne.model;
  s.e.dir_model = safe_normalize(ne.dir_model, {0.0f, 0.0f, 1.0f});
  s.e.distance = std::isfinite(ne.distance) ? std::max(ne.distance, 0.0f) : 3.0e38f;
  s.e.lod = ne.lod;
  s.e.lod_quality = std::isfinite(ne.lod_quality) ? std::clamp(ne.lod_quality, 0.0f, 1.0f) : 1.0f;
  s.e.size_class = cls;
  s.e.texels = texels_of(cls);
  s.e.slot = handle;
  s.e.render_time_ms = ne.now_ms;
  s.e.baked_frame = frame_;
  s.e.n_hist = cfg_.default_usage;
  ModelIndex& mi = model_index(ne.model);
  s.bin = bin_of(s.e.dir_model);
  s.bin_pos = static_cast<std::uint32_t>(mi.bins[s.bin].size());
  mi.bins[s.bin].push_back(index);
  ++mi.count;
  if (az_bins_ <= 64) {
    mi.band_mask[s.bin / static_cast<std::uint32_t>(az_bins_)] |=
        1ull << (s.bin % static_cast<std::uint32_t>(az_bins_));
  }
  used_ += bytes_of(cls);
  ++live_count_;
  ++stats_.inserts;
  return make_id(index);
}

void Cache::clear(Device& dev) {
  for (std::uint32_t i = 0; i < slots_.size(); ++i) {
    if (slots_[i].live) remove(dev, i);
  }
}

CacheStats Cache::stats() const {
  CacheStats s = stats_;
  s.entries = live_count_;
  s.bytes = used_;
  s.budget_bytes = budget_;
  return s;
}

std::vector<EntryId> Cache::ids() const {
  std::vector<EntryId> out;
  for (std::uint32_t i = 0; i < slots_.size(); ++i) {
    if (slots_[i].live) out.push_back(make_id(i));
  }
  return out;
}

}  // namespace canopy::impostor
