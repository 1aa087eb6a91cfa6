// impostor/cache.hpp — the rendering cache (GREMM.md §7) with a direction index (thesis 8.4).
//
// One logical cache per model (instances of a model share impostors: view directions are in
// model space), all sharing one texture-memory budget (cache_mb) and one entry cap.
// Entry = (model, view direction vr, distance dr, LOD, size class, slot, render time) plus the
// usage table n_this/n_last/n_hist:
//   touch(id)     a drawn use: n_this += 1,
//   end_frame()   n_hist = k_hist*n_hist + n_last; n_last = n_this; n_this = 0,
//   usage(id)     c1*n_this + c2*n_last + c3*n_hist; a new entry starts with n_hist =
//   default_usage.
// Eviction takes the lowest usage, never an entry protected this frame (the best fit of a
// visible object, or one still fading out); if nothing can go, insert() fails and the caller
// keeps the best existing impostor.
// Lookup: entries are binned per model on a latitude/longitude grid of their direction (about
// index_bin_deg per bin, trig-free: bands in sin(latitude), sectors in a pseudo-angle); best_fit()
// visits only the bins that can hold a direction within k_dir of the query (a handful), and fewer
// once a good fit is known (FitQuery::hint, last frame's fit), so it costs about the same for 10 or
// 10,000 entries. Entries farther than k_dir from the query have gamma_dir = 0 and are never
// returned as a fit. Memory: bytes per size class = texels^2 * 4 * 4/3 (RGBA8 with mipmaps); used
// bytes never exceed the budget. Does NOT: talk to GL except through Device. Thread-safety: one
// owner.
#pragma once

#include <array>
#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

#include "impostor/config.hpp"
#include "impostor/device.hpp"

namespace canopy::impostor {

struct CacheEntry {
  std::uint32_t model = 0;
  glm::vec3 dir_model{0.0f, 0.0f, 1.0f};  // vr: object->viewer at render time, model space
  float distance = 0.0f;                  // dr
  int lod = 0;
  float lod_quality = 1.0f;
  int size_class = 0;
  int texels = 0;
  SlotHandle slot = kNoSlot;
  double render_time_ms = 0.0;
  std::uint64_t baked_frame = 0;
  float n_this = 0.0f;
  float n_last = 0.0f;
  float n_hist = 0.0f;
};

struct CacheStats {
  std::size_t entries = 0;
  std::uint64_t bytes = 0;
  std::uint64_t budget_bytes = 0;
  std::uint64_t evictions = 0;
  std::uint64_t hits = 0;      // best_fit() found a usable impostor
  std::uint64_t misses = 0;    // it did not
  std::uint64_t examined = 0;  // entries looked at by best_fit() (the lookup's cost)
  std::uint64_t inserts = 0;
  std::uint64_t failed_inserts = 0;
};

// Lookups counted by the caller: best_fit(q, tally) only reads the cache, so several threads
// may search at once, each with its own tally, folded in with add_lookups() afterwards.
struct LookupTally {
  std::uint64_t hits = 0;
  std::uint64_t misses = 0;
  std::uint64_t examined = 0;
};

// What an object needs, for best_fit(): vo = object->viewer in model space (unit).
struct FitQuery {
  std::uint32_t model = 0;
  glm::vec3 vo{0.0f, 0.0f, 1.0f};
  float distance = 0.0f;     // do
  float c = 0.0f;            // bounding_c of the object
  float ri_star = 0.0f;      // optimal texels now (eq 5.16)
  EntryId hint = kNoEntry;   // a likely good fit (last frame's): speeds the search up
  float hint_margin = 0.0f;  // the hint is kept unless another entry beats it by more (hysteresis)
  // Entries at this angle from vo or more (radians) are unusable, as those beyond k_dir are
  // (their quality is still the usual one): the planner's failure rule (Config::failure_frames)
  float max_angle_rad = 4.0f;
};

struct Fit {
  EntryId id = kNoEntry;
  float quality = 0.0f;  // object quality (eq 5.8) of the object drawn with that impostor
};

struct NewEntry {
  std::uint32_t model = 0;
  glm::vec3 dir_model{0.0f, 0.0f, 1.0f};
  float distance = 0.0f;
  int lod = 0;
  float lod_quality = 1.0f;
  int size_class = 0;
  double now_ms = 0.0;
};

class Cache {
 public:
  explicit Cache(const Config& cfg = {});

  // --- size classes ---
  [[nodiscard]] int class_count() const { return static_cast<int>(class_texels_.size()); }
  [[nodiscard]] int texels_of(int size_class) const;
  [[nodiscard]] std::uint64_t bytes_of(int size_class) const;
  // The smallest class with texels >= ri_star (the largest if none is big enough).
  [[nodiscard]] int class_for(float ri_star) const;
  [[nodiscard]] int max_texels() const { return class_texels_.back(); }

  // --- lookup ---
  // The usable entry of highest quality (the hint wins ties and anything within hint_margin).
  [[nodiscard]] Fit best_fit(const FitQuery& q) const;                  // counts a hit or a miss
  [[nodiscard]] Fit best_fit(const FitQuery& q, LookupTally& tally) const;  // ... into `tally`
  void add_lookups(const LookupTally& t) const;                             // a tally into stats()
  [[nodiscard]] float quality_of(EntryId id, const FitQuery& q) const;  // 0 if id is invalid
  // ... of an entry as given (one not baked yet), judged as best_fit() judges those it holds
  [[nodiscard]] float quality_of(const CacheEntry& e, const FitQuery& q) const;
  [[nodiscard]] bool valid(EntryId id) const;
  [[nodiscard]] const CacheEntry* get(EntryId id) const;  // nullptr if invalid

  // --- mutation ---
  // Makes room (evicting unprotected entries, lowest usage first), allocates a slot from the
  // device, stores the entry (protected this frame) and returns its id; if the requested size
  // class cannot fit, smaller classes are tried. kNoEntry when nothing can be evicted.
  EntryId insert(Device& dev, const NewEntry& e);
  void protect(EntryId id);  // not evictable until the next end_frame()
  [[nodiscard]] bool is_protected(EntryId id) const;
  void touch(EntryId id);  // one drawn use this frame
  void end_frame();        // usage-table update; protections expire
  [[nodiscard]] float usage(EntryId id) const;
  void clear(Device& dev);  // releases every slot

  // --- accounting ---
  [[nodiscard]] CacheStats stats() const;
  [[nodiscard]] std::uint64_t budget_bytes() const { return budget_; }
  [[nodiscard]] std::uint64_t used_bytes() const { return used_; }
  [[nodiscard]] std::size_t size() const { return live_count_; }
  // Dense index of a valid id in [0, index_capacity()), for per-entry side arrays.
  [[nodiscard]] std::uint32_t index_of(EntryId id) const { return id & kIndexMask; }
  [[nodiscard]] std::size_t index_capacity() const { return slots_.size(); }
  [[nodiscard]] std::uint64_t frame() const { return frame_; }
  // Every valid id (for tests and diagnostics; O(entries)).
  [[nodiscard]] std::vector<EntryId> ids() const;

 private:
  static constexpr std::uint32_t kIndexBits = 24;
  static constexpr std::uint32_t kIndexMask = (1u << kIndexBits) - 1;

  struct Slot {
    CacheEntry e;
    std::uint32_t generation = 0;
    bool live = false;
    std::uint64_t protected_frame = 0;  // protected while == frame_ + 1
    std::uint32_t bin = 0;
    std::uint32_t bin_pos = 0;
  };
  struct ModelIndex {
    std::vector<std::vector<std::uint32_t>> bins;  // slot indices, band-major
    std::vector<std::uint64_t> band_mask;          // per band: bit a set = sector a not empty
    std::size_t count = 0;
  };

  [[nodiscard]] EntryId make_id(std::uint32_t index) const;
  [[nodiscard]] const Slot* slot_of(EntryId id) const;
  [[nodiscard]] float usage_of(const Slot& s) const;
  struct Prepared {  // per-query constants of the quality evaluation
    float c = 0.0f;
    float c_lo = 0.0f;
    float p_o = 0.0f;
    bool persp_ok = false;
  };
  [[nodiscard]] Prepared prepare(const FitQuery& q) const;
  [[nodiscard]] float base_quality(const CacheEntry& e, const FitQuery& q, const Prepared& p) const;
  // Object quality with entry e, or 0 when it is unusable or cannot exceed `to_beat`.
  [[nodiscard]] float evaluate(const CacheEntry& e, const FitQuery& q, const Prepared& p,
                               float to_beat) const;
  [[nodiscard]] std::uint32_t bin_of(glm::vec3 dir) const;
  [[nodiscard]] int band_of(float y) const;
  [[nodiscard]] int sector_of(float x, float z) const;
  template <typename F>
  void for_each_candidate(const FitQuery& q, float cos_k, float sin_k, F&& f) const;
  ModelIndex& model_index(std::uint32_t model);
  [[nodiscard]] int feasible_class(int wanted, std::uint64_t evictable,
                                   std::size_t evictable_n) const;
  bool evict_one(Device& dev, int only_class = -1);  // -1: any class
  void remove(Device& dev, std::uint32_t index);
  std::uint32_t take_index();

  Config cfg_;
  float k_rad_ = 0.0f;
  float inv_k_rad_ = 0.0f;
  float cos_k_ = 0.0f;
  float sin_k_ = 0.0f;
  float inv_k_persp_ = 0.0f;
  float w_dir_ = 0.0f, w_persp_ = 0.0f, w_lod_ = 0.0f, w_res_ = 0.0f;  // normalised weights
  float base_max_ = 0.0f;
  static constexpr int kWindowSteps = 64;  // search windows are multiples of k_dir/64
  std::array<float, kWindowSteps + 1> window_cos_{};
  std::array<float, kWindowSteps + 1>
      window_sin_{};  // w_persp + w_lod + w_res: the most the non-direction aspects give
  std::vector<int> class_texels_;
  std::uint64_t budget_ = 0;
  std::uint64_t used_ = 0;
  std::size_t live_count_ = 0;
  int el_bins_ = 1;
  int az_bins_ = 1;
  std::vector<Slot> slots_;
  std::vector<std::uint32_t> free_;
  std::vector<ModelIndex> models_;  // indexed by model id (small, dense)
  std::uint64_t frame_ = 0;
  mutable CacheStats stats_;
};

// --- inline: called for every object every frame (planner analysis and assignment).

inline const Cache::Slot* Cache::slot_of(EntryId id) const {
  if (id == kNoEntry) return nullptr;
  const std::uint32_t index = id & kIndexMask;
  if (index >= slots_.size()) return nullptr;
  const Slot& s = slots_[index];
  if (!s.live || (id >> kIndexBits) != s.generation) return nullptr;
  return &s;
}

inline bool Cache::valid(EntryId id) const {
  return slot_of(id) != nullptr;
}

inline const CacheEntry* Cache::get(EntryId id) const {
  const Slot* s = slot_of(id);
  return s ? &s->e : nullptr;
}

inline void Cache::protect(EntryId id) {
  if (slot_of(id)) slots_[id & kIndexMask].protected_frame = frame_ + 1;
}

inline bool Cache::is_protected(EntryId id) const {
  const Slot* s = slot_of(id);
  return s && s->protected_frame == frame_ + 1;
}

inline void Cache::touch(EntryId id) {
  if (slot_of(id)) slots_[id & kIndexMask].e.n_this += 1.0f;
}

}  // namespace canopy::impostor
