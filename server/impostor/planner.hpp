// impostor/planner.hpp — the GREMM frame planner: what to draw true, what to draw as which
// impostor, and which impostors to (re)bake this frame. The module's main header.
//
// STEP BY STEP (once per frame, on the render thread):
//   1. feed last frame's GPU timings: planner.cost().observe_bake / observe_true / observe_quads;
//   2. FrameInput in{camera, now_ms, budget_ms = 1000/target_fps, objects, last_frame_ms};
//   3. const FramePlan& p = planner.plan(in, device);   // bakes are issued through `device`
//   4. draw p.draws: each item has a `current` representation (true geometry at a LOD, or an
//      impostor entry: planner.cache().get(id)) and, during a cross-fade, a `previous` one:
//      draw current with opacity `blend` and previous with 1-blend (thesis 8.1: no hard swaps).
//      A switch's fade is taken to start at the previous frame, at most budget_ms back (its
//      first frame already shows the new representation at dt/transition_ms, not at 0: no
//      frame draws it invisible); a switch back to what the object is fading from reverses the
//      fade from where it stands (no jump, no restart); a switch to a third representation
//      fades from the one the object was fading to.
// What plan() does (GREMM.md §2, §8):
//   importance tau (eq 5.1-5.5) for every object; objects with tau > critical_threshold, or with
//   the camera inside/on their cylinder or within critical_distance_factor*c, are CRITICAL and
//   drawn true at LOD 0; every other object is matched to its best cached impostor (cache.hpp;
//   an object outside both the view and the secondary view keeps the impostor it showed, with
//   its quality re-evaluated, instead of searching); with GREMM, an object that showed an
//   impostor failure_angle_deg or more off its view failure_frames frames running (GREMM.md
//   §10's failure, at 2) may use only nearer ones (it is baked, or drawn true, until one is);
//   with GREMM, NEAR objects, in view within near_true_factor*c, are made critical as well,
//   nearest first, while the free time less the bake floor holds them (promote_near(); one
//   drawn true last frame keeps its place without the floor);
//   free time = budget + carried time - planner overhead (measured with steady_clock) -
//   estimated draw time; candidates = per impostor in use the object with the largest
//   (1-q)*tau and (Config::worst_weight) its lowest-quality user, plus every object with no
//   impostor (q_old = 0); one option per LOD with
//   benefit (q_new - q_old)*tau (the LOD aspect by what the LOD loses at the object's size on
//   screen, quality.hpp) and time phi(model, LOD); greedy by rank/time, rank = (q_new -
//   q_old)*(tau^importance_exponent (0.5; 1 is the thesis's benefit) + worst_weight * the sum of
//   those weights * the object's share of a soft minimum of the qualities, so the scene
//   quality's worst-object term counts too), until the best no longer fits;
//   a bake also saves the true draws of the objects of its model with no impostor that view it
//   within k_dir (they get the new impostor this frame), and their own options are then worth
//   only what they add to that impostor's quality for them (so an empty cache fills in a frame
//   or two rather than drawing most trees true for many); with GREMM, while the camera moves
//   steadily, a bake is rendered from a point ahead of it on its path, up to lead_max_ms ahead
//   and no farther than keeps the impostor at lead_quality seen from the camera now (lead_eye():
//   its error then falls and rises again, so it lasts longer), and q_new counts that start;
//   at least min_bakes_per_frame bakes even if nothing fits (for options that gain at least
//   forced_min_gain: objects that need one), and up to min_bake_fraction*budget of bake time while
//   objects lack an impostor (never starve; that floor is capped by those objects' draw time);
//   unspent time is carried to the next frame (bounded by carry_max_fraction*budget, or, when
//   last_frame_ms is given, the time allotted last frame (budget + its carry) minus the time it
//   took: an integrator, so a steady cost the plan does not see, such as the caller's readback, is
//   absorbed and the mean frame time converges on the budget; debt up to debt_max_fraction*budget,
//   at most carry_max_fraction*budget of it from one frame). Objects on a re-rendered impostor
//   switch to the new one when it fits them better. Objects with no usable impostor that were not
//   baked are drawn true at their coarsest LOD (`fallback`). GREMM then spends what the bakes left
//   of the free time (spare_true_fraction of it; when they stopped at, or skipped, a bake that
//   did not fit, only what the carry's bound would lose) on drawing the non-critical objects in
//   view that gain most quality per millisecond true (at their best LOD) instead of as impostors
//   (`spare_true`; those drawn so last frame get a spare_true_keep bonus against churn). Before any
//   of that, when drawing every non-critical object in view true at LOD 0 costs at most
//   all_true_fraction of the free time (all of it while the last frame was so), the frame draws
//   them all true (`all_true`) and bakes, for the frames after it, only with the time that
//   leaves (no floor, no forced bake): a budget that affords the exact picture gets it. The
//   LOD 0 costs must be measured (CostModel::measured_true_ms), never the initial guess.
//   Config::planner selects the baselines instead: `threshold` (Schaufler 1995: bake for every
//   object whose error 1-q exceeds threshold_error, no budget) and `roundrobin` (a fixed
//   roundrobin_per_frame refreshes per frame, objects in id order, in turn). Every planner caps
//   bakes at max_bakes_per_frame.
// Object ids and model ids are small dense integers (per-id arrays; ids >= 2^21 get no
// cross-fade state). DOES NOT: cull, draw, touch GL, or measure GPU time.
// Thread-safety: a Planner is used by one thread; plan() must not run concurrently. With
// Config::planner_threads = 2 (the default), a frame of 8,192 objects or more has its analysis
// (importance, lookup) split with one helper thread the planner owns; plan() returns only once
// the helper is done, so nothing of it is seen from outside.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "impostor/cache.hpp"
#include "impostor/config.hpp"
#include "impostor/cost.hpp"
#include "impostor/device.hpp"
#include "impostor/geometry.hpp"

namespace canopy::impostor {

struct VisibleObject {
  std::uint32_t object = 0;
  std::uint32_t model = 0;
  int lod_count = 1;       // LODs 0 (finest) .. lod_count-1
  glm::vec3 centre{0.0f};  // world-space centre of the bounding cylinder (mid-height)
  float radius = 0.0f;
  float height = 0.0f;
  float yaw_deg = 0.0f;  // the instance's rotation about +Y (world = R(yaw) * model)
};

struct FrameInput {
  Camera camera;
  double now_ms = 0.0;     // a monotonic clock
  float budget_ms = 0.0f;  // frame budget, e.g. 1000 / target FPS
  std::span<const VisibleObject> objects;
  float last_frame_ms = 0.0f;  // measured work time of the previous frame (0 = unknown)
  // When `camera` was sampled, in milliseconds on a clock of the caller's (only differences
  // between frames count; absent: now_ms). The lead's velocity is the camera's motion between
  // samples, so a caller whose frames take the newest of a client's cameras passes the client's
  // time of it, or its arrival: the frames' own times would make a steady client look unsteady
  // (two of its cameras between some frames, three between others). A frame with the previous
  // frame's sample has no lead. The dead-reckoned secondary view's motion over one frame (eq
  // 5.4's psi) is then that velocity times budget_ms; a repeated sample has none.
  std::optional<double> camera_ms;
};

enum class Kind : std::uint8_t { none, true_geometry, impostor };

struct Representation {
  Kind kind = Kind::none;
  int lod = 0;               // true_geometry: the LOD drawn
  EntryId entry = kNoEntry;  // impostor: the cache entry
  friend bool operator==(const Representation&, const Representation&) = default;
};

struct DrawItem {
  std::uint32_t object = 0;
  Representation current;
  Representation previous;  // kind none unless a cross-fade is running
  float blend = 1.0f;       // opacity of `current`; `previous` gets 1 - blend
  float quality = 1.0f;     // q of `current` (eq 5.8; true = LOD quality)
  float importance = 0.0f;  // tau
  bool critical = false;
  bool fallback = false;                       // drawn true only because no impostor was available
  glm::vec3 view_dir_model{0.0f, 0.0f, 1.0f};  // vo now (object->viewer, model space)
  glm::vec3 render_dir_model{0.0f, 0.0f, 1.0f};  // vr of `current` when it is an impostor
};

struct BakeItem {
  BakeRequest request;
  EntryId replaces = kNoEntry;  // the impostor the object used before (kNoEntry: none)
  float benefit = 0.0f;         // (q_new - q_old) * tau
  float est_ms = 0.0f;          // phi(model, lod)
  bool forced = false;          // taken by the never-starve rule, not because it fit
};

struct FramePlan {
  std::uint64_t frame = 0;
  std::vector<DrawItem> draws;  // one per input object, same order
  std::vector<BakeItem> bakes;  // in the order they were issued to the device
  float budget_ms = 0.0f;
  float carry_in_ms = 0.0f;          // time carried from the previous frame (may be negative)
  float overhead_ms = 0.0f;  // the planner's own measured time this frame (not the device's)
  float charged_overhead_ms = 0.0f;  // what was subtracted for it when budgeting
  float est_draw_ms = 0.0f;          // estimated draw time of `draws`
  float est_bake_ms = 0.0f;          // estimated time of `bakes`
  float free_ms = 0.0f;              // time available for bakes before the greedy pass
  float unbaked_draw_ms = 0.0f;      // estimated draw time of objects with no impostor (true)
  float planned_ms = 0.0f;           // charged overhead + est_draw + est_bake
  float carry_out_ms = 0.0f;         // unspent time saved for the next frame
  // The draws as analysed (critical trees, impostors, fallbacks) and the charged overhead
  // alone exceed the budget (carry aside): the frame time is set by those floors and the
  // never-starve bakes, and the target is out of the planner's reach this frame.
  bool floor_bound = false;
  bool leading = false;  // the camera moved steadily: bakes lead it this frame (lead_max_ms)
  float scene_quality = 1.0f;        // eq 5.7
  float quality_min = 1.0f;          // ... its worst object's quality
  float quality_mean = 1.0f;         // ... and the importance-weighted mean
  std::uint32_t critical = 0, impostors = 0, true_draws = 0, fallbacks = 0, forced_bakes = 0;
  std::uint32_t failed_bakes = 0;  // chosen but the cache had no room
  std::uint32_t spare_true = 0;    // non-critical objects drawn true with spare time
  bool all_true =
      false;  // the whole view fitted true: every tree true at LOD 0, bakes from the rest
};

class Planner {
 public:
  explicit Planner(const Config& cfg = {});
  // Shares `shared` (which must outlive the planner) with other planners: several viewers of
  // one scene then reuse each other's impostors (views are per planner, impostors per model).
  // Plans of planners sharing a cache must not run concurrently; each plan() starts a cache
  // frame, so an entry is protected during the plan that uses it and the draw that follows.
  Planner(const Config& cfg, Cache& shared);
  ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  // Plans one frame (see the header comment). The returned reference stays valid until the
  // next call. Bakes are issued to `dev` (allocate/release/bake) before it returns.
  const FramePlan& plan(const FrameInput& in, Device& dev);

  // Quality value of each LOD of a model (eq 5.13, res/res_max; LOD 0 = 1). Without it,
  // LOD n has lod_quality_step^n.
  void set_lod_quality(std::uint32_t model, std::vector<float> quality_per_lod);
  [[nodiscard]] float lod_quality_of(std::uint32_t model, int lod) const;

  CostModel& cost() { return cost_; }
  [[nodiscard]] const CostModel& cost() const { return cost_; }
  [[nodiscard]] const Cache& cache() const { return cache_; }
  [[nodiscard]] const Config& config() const { return cfg_; }
  [[nodiscard]] const FramePlan& last_plan() const { return plan_; }
  void reset(Device& dev);  // drops every impostor and all state

 private:
  struct Work;
  struct Option;
  struct ObjState;

  class Helper;

  float analyse(const FrameInput& in);  // returns the estimated draw time
  // Near objects to true geometry while the free time allows (for one not drawn so last frame,
  // after `floor_ms` for bakes); returns what that adds to the draws.
  float promote_near(float room, float floor_ms);
  // Reads only (the cache, per-object state): runs on two threads at once for large frames.
  void analyse_one(const VisibleObject& o, Work& w, LookupTally& tally) const;
  void estimate_draw(Work& w, const ObjState* st) const;
  void protect_shown(const Work& w, const ObjState* st);
  bool start_helper();  // false if the thread cannot be started (then never tried again)
  void select_gremm(float free_ms, bool all_true);
  float served_by(const Work& w, int lod, std::size_t& scan_left);
  void mark_served();
  void select_threshold();
  void select_roundrobin();
  void select_spare_true();
  // True (and `extra`, what the true view adds to the draws) when the whole view fits.
  bool select_all_true(float free_ms, float& extra);
  bool true_option(std::uint32_t wi, float q_cur, float cur_ms, int below_lod, float keep,
                   Option& out) const;
  void push_options(std::uint32_t wi, float q_old, std::vector<Option>& options) const;
  [[nodiscard]] float importance_weight(float tau) const;  // tau^importance_exponent
  [[nodiscard]] float option_weight(const Work& w, float q_old) const;
  void note_worst(float q, float tau);
  void weigh_worst();
  float new_quality(const Work& w, int lod) const;
  float new_quality(const Work& w, int lod, float res) const;
  float fresh_res(const Work& w) const;
  void execute_bakes(Device& dev);
  bool leading() const { return plan_.leading; }  // set once per plan, from lead_step_
  CacheEntry fresh_entry(const Work& w, int lod) const;
  glm::vec3 lead_eye(const Work& w, int lod, glm::vec3& dir_model, float& distance) const;
  void rematch(Work& w) const;
  void begin_candidates();
  void note_candidate(std::uint32_t wi);
  void assign();
  void finish_accounting(float charged_overhead);
  [[nodiscard]] std::uint16_t next_over_run(const Work& w, const Representation& rep,
                                            const DrawItem& d, std::uint16_t run) const;
  [[nodiscard]] float carry_in(const FrameInput& in, float budget) const;
  // The most this frame can carry to the next: carry_max_fraction * budget.
  [[nodiscard]] float max_carry_out_ms() const;
  [[nodiscard]] FitQuery query_of(const Work& w) const;
  [[nodiscard]] float draw_cost(const Representation& r, std::uint32_t model) const;
  struct Fade {
    Representation prev;  // kind none: no cross-fade
    double since_ms = 0.0;
  };
  [[nodiscard]] Fade next_fade(const ObjState& st, const Representation& rep) const;
  [[nodiscard]] double blend_at(const Fade& f, double t_ms) const;
  ObjState* state_of(std::uint32_t object);
  [[nodiscard]] const ObjState* find_state(std::uint32_t object) const;  // never grows
  ObjState* grow_states(std::uint32_t object);  // state_of's slow path
  // dead_reckoning_k for this frame: psi of eq 5.4 from the camera's velocity between samples
  // (`sampled`: the caller gave camera_ms, finite)
  float reckoning_frames(bool sampled, double camera_ms, float budget_ms) const;
  void init_derived();  // what the constructors take from cfg_: LOD defaults, the failure rule

  Config cfg_;
  CostModel cost_;
  AngleAtLeast at_failure_angle_{0.0f};  // failure_angle_deg, as Metrics tests it (init_derived)
  bool failure_rule_ = false;            // Config::failure_frames applies (GREMM, on; init_derived)
  std::unique_ptr<Cache> own_cache_;  // null when the cache is shared
  Cache& cache_;
  FramePlan plan_;
  std::uint64_t frame_ = 0;
  CameraFrame cam_;
  CameraFrame sec_cam_;
  glm::vec3 lead_step_{0.0f};      // where the camera goes in lead_max_ms at its velocity
  glm::vec3 last_velocity_{0.0f};  // the camera's, metres per millisecond, over the last frame
  bool sec_differs_ = false;
  Camera prev_camera_;
  bool has_prev_ = false;
  float last_budget_ = 0.0f;  // the previous frame's budget and carry (its allotment: the sum)
  float last_carry_in_ = 0.0f;
  float last_carry_out_ = 0.0f;
  float tail_ema_ms_ = 0.0f;
  float min_scale_ = 0.0f;  // weigh_worst(): the worst-object term's scale (0 = off) ...
  float min_q_ = 0.0f;      // ... and the lowest quality of a non-critical object
  // ... from the analysis (note_candidate): the lowest quality so far, the sum of the weights,
  // and the soft minimum's sum exp(-kWorstSharpness (q - lowest)), rescaled as the lowest falls
  float worst_q_ = 2.0f;
  double worst_t_ = 0.0;
  double worst_z_ = 0.0;
  float spare_ms_ = 0.0f;   // free time the greedy left unspent this frame
  bool last_all_true_ = false;  // the previous frame was all true (select_all_true's hysteresis)
  float device_ms_ = 0.0f;  // time spent in the device's calls this frame (not overhead)
  std::uint32_t rr_cursor_ = 0;
  bool rr_started_ = false;
  double now_ms_ = 0.0;
  double prev_now_ms_ = 0.0;  // the previous plan's now_ms (where a switch's fade starts)
  double prev_camera_ms_ = 0.0;  // when prev_camera_ was sampled (FrameInput::camera_ms)

  std::unique_ptr<Helper> helper_;  // started by the first frame of kParallelObjects or more
  bool helper_failed_ = false;      // the thread could not be started: the analysis runs alone
  std::vector<Work> work_;
  std::vector<Option> options_;
  std::vector<std::uint32_t> unbaked_;  // GREMM: work indices of objects with no impostor
  std::vector<std::uint32_t> near_;     // in view within near_true_factor*c (promote_near())
  struct Serving {
    std::uint32_t index = 0;  // into unbaked_
    float quality = 0.0f;     // what the new impostor gives that object (< 0: the baked one)
  };
  std::vector<Serving> serving_;  // served_by()'s find, ascending by index
  struct Chosen {
    std::uint32_t work = 0;
    int lod = 0;
    float benefit = 0.0f;
    float time = 0.0f;
    float q_new = 0.0f;
    bool forced = false;
  };
  std::vector<Chosen> chosen_;
  std::vector<std::uint32_t> entry_candidate_;  // per cache index: its candidate's work index
                                                // (valid when entry_stamp_ == frame_)
  std::vector<std::uint32_t> entry_worst_;      // per cache index: its lowest-quality user
  std::vector<std::uint64_t> entry_stamp_;
  std::vector<EntryId> entry_replacement_;        // per cache index: new entry baked for it
  std::vector<std::uint64_t> replacement_stamp_;  // ... valid when == frame_
  std::vector<std::uint32_t> used_entries_;       // cache indices with a candidate this frame
  std::vector<ObjState> states_;                  // per object id
  std::vector<std::vector<float>> lod_quality_;   // per model
  std::uint32_t bakes_this_frame_ = 0;
  std::vector<EntryId> fresh_entries_;  // baked this frame
  std::array<float, CostModel::kMaxLods> default_lod_quality_{};
};

}  // namespace canopy::impostor
