// impostor/config.hpp — every weight and threshold of the GREMM policy, in one struct.
//
// Usage: fill what you care about (or load it from JSON with load_config), then call
// resolved() once; every component of the module takes a resolved Config.
//
// Rules: a field left at 0 means "use the default" (listed next to each field). Fields marked
// [off] also accept a negative value meaning "switch this off" (resolved() turns it into 0),
// e.g. wr = -1 disables the random importance term, cache_mb = -1 gives a zero-size cache.
// JSON keys are the field names (snake_case); unknown keys, wrong types and out-of-range
// values are rejected with a named error code and a one-line message.
//
// Does NOT: read files (the caller parses JSON), or validate a Config built in code (resolved()
// clamps such values into range instead). Thread-safety: plain data.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace canopy::impostor {

enum class PlannerKind : std::uint8_t {
  gremm,       // budgeted greedy benefit/time plan (GREMM.md §8) — the default
  threshold,   // Schaufler 1995: re-render as soon as the error passes a threshold, no budget
  roundrobin,  // a fixed number of refreshes per frame, objects in turn
};

struct Config {
  // --- importance, eq 5.1-5.5 -----------------------------------------------------------
  float wp = 0;                // weight of the primary view                       (default 1)
  float ws = 0;                // weight of the dead-reckoned secondary view [off] (default 0.5)
  float wr = 0;                // weight of the random term [off]                  (default 0.05)
  float ks = 0;                // weight of apparent size in g                     (default 1)
  float kf = 0;                // weight of foreground (dn/d) in g [off]           (default 0.5)
  float kc = 0;                // weight of horizontal centring in g [off]         (default 0.5)
  float dead_reckoning_k = 0;  // secondary view = now + k*(one frame's motion), frames (default 4)
  int seed = 0;                // seed of the random importance term (default 1)

  // --- learned cost, eq 5.6 (milliseconds) ------------------------------------------------
  float cost_ema_k = 0;       // learning rate k of the EMA                    (default 0.2)
  float initial_bake_ms = 0;  // cost of one impostor bake before any sample    (default 2)
  float initial_true_ms = 0;  // cost of drawing one object true, before samples (default 1)
  float initial_quad_ms = 0;  // cost of drawing one impostor quad              (default 0.002)

  // --- quality, eq 5.7-5.18 ---------------------------------------------------------------
  float w_dir = 0;             // weight of the view-direction aspect (5.9)    (default 1)
  float w_persp = 0;           // weight of the perspective aspect (5.12) [off] (default 0.5)
  float w_lod = 0;             // weight of the LOD aspect (5.14) [off]         (default 1)
  float w_res = 0;             // weight of the resolution aspect (5.18) [off]  (default 0.5)
  float k_dir_deg = 0;         // largest tolerated view-direction angle, degrees (default 20)
  float k_persp = 0;           // largest tolerated perspective error, metres     (default 1)
  float cmin = 0;              // scene quality: weight of the worst object [off]   (default 0.25)
  float cmax = 0;              // scene quality: weight of the best object [off]    (default 0.25)
  float cmean = 0;             // scene quality: weight of the importance-weighted mean (default 1)
  float lod_quality_step = 0;  // LOD n quality = step^n unless the model says (default 0.7)
  // LOD aspect from the detail a LOD loses on screen: an LOD keeping the fraction s of the
  // full model's detail (its quality value) misses (1-s)*ri* pixels' worth on a tree ri*
  // texels across, and gamma_lod = 1 - (1-s)*ri*/k_lod_px (0 past k). A coarse LOD costs a
  // far tree little and a near one much. [off: the plain quality value, thesis 5.14]
  float k_lod_px = 0;  // (default 128)

  // --- critical objects -------------------------------------------------------------------
  float critical_threshold = 0;        // importance above this -> true geometry (default 0.7)
  float critical_distance_factor = 0;  // camera within factor*c -> true (>= 1) (default 1.25)
  // Near objects (GREMM): in view within this * c (>= 1) and not critical, drawn true while
  // the free time less the bake floor (min_bake_fraction) allows, nearest first. Within about 1.6 c
  // a bake is stale again a frame or two later (thesis-23k-160's flythrough re-baked such trees
  // every second frame: 18 % of its bakes, for a worse picture than drawing them true;
  // docs/results.md, twenty-sixth run) [off: impostors like the rest]         (default 1.6)
  float near_true_factor = 0;
  // Cluster impostors (thesis 8.3): a k-means cluster of trees whose bounding sphere is farther
  // than cluster_factor times its radius is planned, baked and drawn as one object (its trees
  // at their coarsest LOD in one impostor), back to single trees below 0.8 times that (the
  // engine decides; the policy sees one more object) [>= 1.5; 0 or negative: off] (default off)
  float cluster_factor = 0;

  // --- cache, §7 ----------------------------------------------------------------------------
  float c1 = 0;             // usage weight of n_this              (default 1)
  float c2 = 0;             // usage weight of n_last [off]        (default 1)
  float c3 = 0;             // usage weight of n_hist [off]        (default 0.5)
  float k_hist = 0;         // n_hist = k_hist*n_hist + n_last, in (0,1) (default 0.5)
  float default_usage = 0;  // n_hist of a freshly inserted impostor     (default 4)
  float cache_mb = 0;       // texture memory budget, MiB, for cache and GL atlas alike (the
                            // engine allocates the atlas at this size when it starts); a budget
                            // below two max_texels layers lowers max_texels [off = zero-size
                            // cache] (default 64)
  int min_texels = 0;       // smallest texture size class (square, power of two) (default 32)
  int max_texels = 0;       // largest texture size class, rmax of eq 5.18 (default 512)
  int max_impostors = 0;    // hard cap on entries, all models together (default 4096)
  // The budget holds at least this many impostors of the largest size class: classes too big
  // for that are not used. A few large impostors shared by every tree in view left nothing to
  // evict, ever (a 4 MiB cache wedged at 14 entries, trees drawn true for want of one)
  int min_largest = 0;      // [off: every class up to max_texels]              (default 16)
  float index_bin_deg = 0;  // angular size of the direction index bins (default = k_dir_deg)

  // --- planning, §8 -------------------------------------------------------------------------
  PlannerKind planner = PlannerKind::gremm;
  // The greedy ranks bakes by importance^this x quality gain per millisecond; 1 is the thesis's
  // benefit (importance x gain). Below 1 it leans less on importance: the picture counts every
  // tree's pixels, and the scene quality its worst tree, and with the full weight the far trees
  // were left stale while near ones were re-baked every frame (docs/results.md, 21st run).
  // BakeItem::benefit stays the thesis's                                        (default 0.5)
  float importance_exponent = 0;
  // ... and counts the scene quality's worst objects (its cmin term), which the thesis's
  // benefit leaves out: an option's weight gains worst_weight x (the sum of every object's
  // weight) x its object's share of a soft minimum of the qualities, exp(-50 (q - q_min)) over
  // their sum; and each impostor in use also offers its lowest-quality user as a candidate.
  // Far trees were left at 0.8 and lower, where threshold 0.1 keeps every tree above 0.9
  // (docs/results.md, 23rd run) [off: the thesis's rank, one candidate per impostor] (default 1)
  float worst_weight = 0;
  // Bakes lead the camera (GREMM; while the camera's velocity, between its samples, changed by
  // at most 25 % since the last frame's: FrameInput::camera_ms): an impostor is rendered from
  // where the camera will be, at that velocity, up to this many milliseconds ahead, as far as
  // it can lead before the impostor, seen from where the camera is, falls to lead_quality
  // (nearer where the point would come within the critical distance). Its error then falls and
  // rises again instead of only rising, so it stays good about twice as long (docs/results.md,
  // 27th run) [off: rendered from the camera, as the thesis does]                (default 500)
  float lead_max_ms = 0;
  float lead_quality = 0;  // ... the quality a leading bake may start at           (default 0.95)
  // GREMM: an object shows an impostor failure_angle_deg or more off its view (GREMM.md §10: a
  // failure once shown two frames running) this many frames in a row at most; then it may use
  // only impostors nearer its view, so it is baked (it has no impostor: the never-starve floor
  // counts it) or drawn true at its coarsest LOD, and stays so until one is nearer. k_dir
  // tolerates up to 20 degrees: such impostors are usable, just never two frames running.
  // Taking k_dir down to 18 instead lowers every impostor's direction quality and cost
  // thesis-23k-160 0.2 dB (docs/results.md, 29th-30th runs) [off: the thesis's rule] (default 1)
  int failure_frames = 0;
  float carry_max_fraction = 0;  // carried time bounded by this * frame budget [off] (default 0.5)
  // Time owed by frames that ran over their allotment (measured, see FrameInput::last_frame_ms)
  // is carried up to this * budget, so the mean frame time meets the budget even when the
  // floors (critical trees, forced bakes) overrun it for a few frames; one frame adds at most
  // carry_max_fraction * budget of debt, so a stall is forgiven rather than repaid [no debt
  // beyond carry_max_fraction]                                                 (default 2)
  float debt_max_fraction = 0;
  int min_bakes_per_frame = 0;   // never starve: bakes forced per frame [off]        (default 1)
  // Never starve those that need it: a bake beyond the budget is forced only for an option
  // that raises its object's quality by at least this; when every impostor is good, the
  // frame rate wins [off: any improvement]                                    (default 0.25)
  float forced_min_gain = 0;
  // Never starve, in time: the greedy may spend at least this fraction of the frame budget on
  // bakes even when draws already fill the frame (objects without an impostor are drawn true
  // until baked, which is what fills it: without a floor that state feeds itself), but never
  // more than those objects' estimated draw time, the most the bakes can save [off]
  float min_bake_fraction = 0;   //                                                    (default 0.25)
  int max_bakes_per_frame = 0;   // safety cap on bakes in one frame                  (default 64)
  // Spare time to true geometry: when the bakes leave part of the free time unspent, having
  // run out of bakes worth making, the non-critical objects that gain most quality per
  // millisecond are drawn true (at the LOD with the best gain per millisecond for their size on
  // screen) instead of as impostors, up to this fraction of the unspent time. (Time left
  // before a bake that does not fit, where the greedy stops or which it skips as not worth
  // forcing, is carried to the next frame instead; only what the carry's bound would lose is
  // spare.) At a loose target the frame then costs the budget and looks better, rather than
  // coming early [off: unspent time is only carried]                           (default 1)
  float spare_true_fraction = 0;
  // ... and an object drawn true last frame (not critical now) has its gain per millisecond
  // multiplied by this, so the set drawn true does not churn from frame to frame (default 1.5)
  float spare_true_keep = 0;
  // The whole view true when it fits: when drawing every non-critical object in view true at
  // LOD 0 costs at most this fraction of the free time (all of it while the last frame was
  // drawn so, against flapping), that frame draws them all true and bakes only with the time
  // that leaves. A budget that affords true geometry gets its exact picture. Judged on measured
  // LOD 0 costs only, so not in a view's first frame [off] (default 0.9)
  float all_true_fraction = 0;
  int roundrobin_per_frame = 0;  // roundrobin baseline: refreshes per frame          (default 2)
  float threshold_error = 0;     // threshold baseline: re-render when 1-q > this     (default 0.25)
  float overhead_ema_k = 0;      // EMA rate of the planner's own measured overhead   (default 0.2)
  bool ignore_overhead = false;  // true: do not charge the planner's own time (tests only)
  // Threads for the analysis of frames of 8,192 objects or more: 1 = the caller's alone, 2 =
  // with one helper thread per planner (the plan is the same either way)         (default 2)
  int planner_threads = 0;

  // --- transitions and metrics ------------------------------------------------------------
  float transition_ms = 0;      // cross-fade time between representations [off] (default 250)
  // Impostor failure / pop angle, GREMM §10, for Metrics, and for the planner's failure rule
  // (failure_frames): a smaller angle makes GREMM re-bake sooner, not just count more (default 18)
  float failure_angle_deg = 0;

  // Every 0 replaced by its default, every [off] negative by 0, everything clamped into range.
  // Idempotent: resolving a resolved Config returns it unchanged.
  [[nodiscard]] Config resolved() const;
  bool is_resolved = false;  // set by resolved(); not a JSON key
};

enum class ConfigError : std::uint8_t {
  none,
  not_an_object,
  unknown_key,
  wrong_type,
  out_of_range
};

// One-line text for an error code (for logs; tests assert the code).
const char* config_error_name(ConfigError e);

// Reads the keys present in `j` into `out` (keys absent keep their current value). On error
// returns the code, fills `error` with a one-line message naming the key, and leaves `out`
// unchanged.
ConfigError load_config(const nlohmann::json& j, Config& out, std::string& error);

// The resolved configuration as JSON (every key, with its effective value).
nlohmann::json config_to_json(const Config& c);

}  // namespace canopy::impostor
