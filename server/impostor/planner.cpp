#include "impostor/planner.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <mutex>
#include <system_error>
#include <thread>

#include "impostor/importance.hpp"
#include "impostor/quality.hpp"

namespace canopy::impostor {
namespace {

using Clock = std::chrono::steady_clock;

float ms_since(Clock::time_point t0) {
  return std::chrono::duration<float, std::milli>(Clock::now() - t0).count();
}

constexpr std::uint32_t kMaxObjects = 1u << 21;  // per-object state is a dense array
// Frames this large have their analysis split with the helper thread (planner_threads = 2):
// about 1 ms of work here, against tens of microseconds to wake the helper and wait for it.
constexpr std::size_t kParallelObjects = 8192;
constexpr std::size_t kAnalysisBlock = 256;  // objects per block of the analysis
constexpr float kHysteresis =
    0.02f;  // keep the displayed impostor unless another is this much better
constexpr float kMinGain = 0.002f;  // q_new - q_old below this is rounding, not an improvement
// Bakes lead the camera (Config::lead_max_ms) while its velocity changed by at most this
// fraction since the last frame.
constexpr float kSteadyMotion = 0.25f;
// The secondary view's extrapolation, frames, at most (the bound Config puts on
// dead_reckoning_k): a sample time that hardly advances would otherwise send it anywhere.
constexpr double kMaxReckoningFrames = 1000.0;
// served_by() looks at this many objects without an impostor per frame, at most (a few ms)
constexpr std::size_t kMaxServedScan = std::size_t{1} << 18;
// The worst-object term of the rank (Config::worst_weight): the soft minimum's sharpness, and
// the gap past which an object's share is below e^-20 and left out.
constexpr float kWorstSharpness = 50.0f;
constexpr float kWorstGap = 20.0f / kWorstSharpness;

bool finite3(glm::vec3 v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// world_to_model (geometry.hpp) with the rotation's cosine and sine given: the analysis caches
// them per object rather than take the trigonometry again every frame.
glm::vec3 to_model(glm::vec3 v, float cs, float sn) {
  return {v.x * cs - v.z * sn, v.y, v.x * sn + v.z * cs};
}

float finite_or(float v, float fallback) {
  return std::isfinite(v) ? v : fallback;
}

}  // namespace

struct Planner::Work {
  const VisibleObject* o = nullptr;
  float tau = 0.0f;
  float d = 0.0f;
  float c = 0.0f;
  float ri_star = 0.0f;
  float est_ms = 0.0f;  // draw cost as analysed (before bakes)
  glm::vec3 vo{0.0f, 0.0f, 1.0f};
  float cos_yaw = 1.0f, sin_yaw = 0.0f;  // world_to_model's rotation, kept for the yaw cache
  int lods = 1;
  int true_lod = -1;  // >= 0: drawn true at this LOD with spare time (select_spare_true)
  bool critical = false;
  bool in_view = false;  // in the primary view (g > 0)
  bool chosen = false;
  float served_q = 0.0f;  // > 0: a bake chosen this frame for another object serves it this well
  bool baked = false;
  bool rematched = false;  // rematch() has seen this frame's bakes (it runs once)
  // It showed impostors failure_angle_deg or more off failure_frames frames running: only
  // nearer ones are usable this frame (Config::failure_frames; query_of() says so)
  bool guarded = false;
  Fit fit;
};

struct Planner::Option {
  float ratio = 0.0f;
  float benefit = 0.0f;
  float time = 0.0f;
  float q_new = 0.0f;
  float q_old = 0.0f;
  std::uint32_t work = 0;
  int lod = 0;
  float keep = 1.0f;  // spare-time options: the churn bonus in `ratio`
};

struct Planner::ObjState {
  Representation cur;
  Fade fade;  // what `cur` fades from, and since when
  std::uint64_t last_frame = 0;
  float yaw = 0.0f;
  float cs = 1.0f;
  float sn = 0.0f;
  bool yaw_valid = false;
  // Frames running it showed an impostor failure_angle_deg or more off its view, or was drawn
  // true while guarded (Config::failure_frames)
  std::uint16_t over_run = 0;
};

// One helper thread: run(n, f) has [0, n) done in blocks of kBlock, the caller calling f(lo, hi, 0)
// and the helper f(lo, hi, 1), and returns when both are done. Each takes the next block not yet
// taken (one atomic counter): a helper that wakes late, or runs on a slower or busier core,
// does fewer, rather than the frame waiting for its fixed half (objects come in spatial order,
// so halves would also give one thread everything in view). The job is a pointer to the
// caller's f, valid until run() returns.
class Planner::Helper {
 public:
  Helper() : thread_([this] { loop(); }) {}
  ~Helper() {
    {
      std::lock_guard<std::mutex> lock(m_);
      quit_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  Helper(const Helper&) = delete;
  Helper& operator=(const Helper&) = delete;

  void run(std::size_t n, const std::function<void(std::size_t, std::size_t, int)>& f) {
    {
      std::lock_guard<std::mutex> lock(m_);
      job_ = &f;
      n_ = n;
      next_.store(0, std::memory_order_relaxed);
      done_ = false;
      ++generation_;
    }
    wake_.notify_one();
    blocks(n, 0, f);
    std::unique_lock<std::mutex> lock(m_);
    finished_.wait(lock, [this] { return done_; });
    job_ = nullptr;
  }

 private:
  static constexpr std::size_t kBlock = kAnalysisBlock;
  void blocks(std::size_t n, int t, const std::function<void(std::size_t, std::size_t, int)>& f) {
    for (std::size_t lo = next_.fetch_add(kBlock, std::memory_order_relaxed); lo < n;
         lo = next_.fetch_add(kBlock, std::memory_order_relaxed))
      f(lo, std::min(n, lo + kBlock), t);
  }

  void loop() {
    std::uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(m_);
    for (;;) {
      wake_.wait(lock, [&] { return quit_ || generation_ != seen; });
      if (quit_) return;
      seen = generation_;
      const auto* job = job_;
      const std::size_t n = n_;
      lock.unlock();
      blocks(n, 1, *job);
      lock.lock();
      done_ = true;
      finished_.notify_one();
    }
  }

  std::mutex m_;
  std::condition_variable wake_, finished_;
  const std::function<void(std::size_t, std::size_t, int)>* job_ = nullptr;
  std::size_t n_ = 0;
  std::atomic<std::size_t> next_{0};  // the next block's first object (both threads take from it)
  std::uint64_t generation_ = 0;
  bool done_ = false;
  bool quit_ = false;
  std::thread thread_;  // last: it starts once the members it uses exist
};

Planner::Planner(const Config& cfg, Cache& shared)
    : cfg_(cfg.resolved()), cost_(cfg_), cache_(shared) {
  init_derived();
}

Planner::Planner(const Config& cfg)
    : cfg_(cfg.resolved()),
      cost_(cfg_),
      own_cache_(std::make_unique<Cache>(cfg_)),
      cache_(*own_cache_) {
  init_derived();
}

void Planner::init_derived() {
  at_failure_angle_ = AngleAtLeast(glm::radians(cfg_.failure_angle_deg));
  failure_rule_ = cfg_.failure_frames > 0 && cfg_.planner == PlannerKind::gremm;
  for (int lod = 0; lod < CostModel::kMaxLods; ++lod) {
    default_lod_quality_[static_cast<std::size_t>(lod)] = lod_quality(lod, cfg_.lod_quality_step);
  }
}

Planner::~Planner() = default;

void Planner::set_lod_quality(std::uint32_t model, std::vector<float> q) {
  if (model >= (1u << 20)) return;
  if (model >= lod_quality_.size()) lod_quality_.resize(model + 1);
  for (float& v : q) v = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 1.0f;
  lod_quality_[model] = std::move(q);
}

float Planner::lod_quality_of(std::uint32_t model, int lod) const {
  if (model < lod_quality_.size() && lod >= 0 &&
      static_cast<std::size_t>(lod) < lod_quality_[model].size()) {
    return lod_quality_[model][static_cast<std::size_t>(lod)];
  }
  return default_lod_quality_[static_cast<std::size_t>(
      std::clamp(lod, 0, CostModel::kMaxLods - 1))];
}

void Planner::reset(Device& dev) {
  cache_.clear(dev);
  states_.clear();
  has_prev_ = false;
  rr_started_ = false;
  last_carry_out_ = 0.0f;
}

// Called twice per object per frame: the common case (state exists) stays small enough to inline.
inline Planner::ObjState* Planner::state_of(std::uint32_t object) {
  if (object < states_.size() && object < kMaxObjects) return &states_[object];
  return grow_states(object);
}

inline const Planner::ObjState* Planner::find_state(std::uint32_t object) const {
  return object < states_.size() ? &states_[object] : nullptr;
}

Planner::ObjState* Planner::grow_states(std::uint32_t object) {
  if (object >= kMaxObjects) return nullptr;
  states_.resize(std::max<std::size_t>(object + 1, states_.size() * 2));
  return &states_[object];
}

FitQuery Planner::query_of(const Work& w) const {
  FitQuery q{w.o->model, w.vo, w.d, w.c, w.ri_star};
  if (w.guarded) q.max_angle_rad = at_failure_angle_.radians();
  return q;
}

// --- analysis: importance, critical objects, best cached impostor ------------------------------

void Planner::analyse_one(const VisibleObject& o, Work& w, LookupTally& tally) const {
  w = Work{};
  w.o = &o;
  w.lods = std::clamp(o.lod_count, 1, CostModel::kMaxLods);
  const Cylinder cyl{o.centre, std::max(finite_or(o.radius, 0.0f), 0.0f),
                     std::max(finite_or(o.height, 0.0f), 0.0f)};
  if (!finite3(o.centre)) {
    w.critical = true;  // garbage position: draw it as it is, never plan for it
    w.est_ms = cost_.true_ms(o.model, 0);
    return;
  }
  w.c = bounding_c(cyl);
  const glm::vec3 to_viewer = cam_.position - cyl.centre;
  w.d = std::max(glm::length(to_viewer), 0.0f);
  if (!std::isfinite(w.d)) w.d = 3.0e38f;
  const glm::vec3 vo_world =
      w.d > 1e-12f && w.d < 3.0e38f ? to_viewer / w.d : glm::vec3(0.0f, 0.0f, 1.0f);
  const ObjState* st = find_state(o.object);
  const float yaw = finite_or(o.yaw_deg, 0.0f);
  // world_to_model with the cached rotation (inverse of +yaw about +Y); a stale one is
  // computed here the same way and stored after the analysis, which only reads.
  const bool cached = st && st->yaw_valid && st->yaw == yaw;
  w.cos_yaw = cached ? st->cs : std::cos(glm::radians(yaw));
  w.sin_yaw = cached ? st->sn : std::sin(glm::radians(yaw));
  w.vo = to_model(vo_world, w.cos_yaw, w.sin_yaw);
  // c and the primary view's vector to the object are known already (-to_viewer is exact).
  const float g1 = view_importance_from(cfg_, cam_, cyl, w.c, -to_viewer);
  const float g2 =
      sec_differs_ ? view_importance_from(cfg_, sec_cam_, cyl, w.c, cyl.centre - sec_cam_.position)
                   : g1;
  const float rnd =
      cfg_.wr > 0.0f ? random01(static_cast<std::uint64_t>(cfg_.seed), frame_, o.object) : 0.0f;
  w.tau = importance(cfg_, g1, g2, rnd);
  w.in_view = g1 > 0.0f;
  w.critical = w.tau > cfg_.critical_threshold || inside_cylinder(cyl, cam_.position) ||
               w.d <= w.c * cfg_.critical_distance_factor;
  w.ri_star =
      optimal_texels(cam_.width_px, std::max(2.0f * cyl.radius, cyl.height), w.d, cam_.tan_half_h);
  if (w.critical) {
    estimate_draw(w, st);
    return;
  }
  w.guarded =
      failure_rule_ && st && st->last_frame + 1 == frame_ && st->over_run >= cfg_.failure_frames;
  FitQuery q = query_of(w);
  const bool shown = st && st->last_frame + 1 == frame_ && st->cur.kind == Kind::impostor;
  if (shown && g1 == 0.0f && g2 == 0.0f) {
    // Outside both the view and the dead-reckoned view: nobody sees it, so it keeps its
    // impostor (quality re-evaluated) without a search. Anything coming into view is searched.
    const float q_cur = cache_.quality_of(st->cur.entry, q);
    if (q_cur > 0.0f) {
      w.fit = Fit{st->cur.entry, q_cur};
      estimate_draw(w, st);
      return;
    }
  }
  if (shown) {  // hysteresis: keep the impostor on screen unless another is clearly better
    q.hint = st->cur.entry;
    q.hint_margin = kHysteresis;
  }
  w.fit = cache_.best_fit(q, tally);
  estimate_draw(w, st);
}

// What drawing the object will cost as things stand (its fit, and what it fades from).
void Planner::estimate_draw(Work& w, const ObjState* st) const {
  Representation r{Kind::true_geometry, w.critical ? 0 : w.lods - 1, kNoEntry};
  if (!w.critical && w.fit.id != kNoEntry) r = {Kind::impostor, 0, w.fit.id};
  w.est_ms = draw_cost(r, w.o->model);
  if (!st || st->last_frame + 1 != frame_) return;
  if (r == st->cur && st->fade.prev.kind == Kind::none) return;  // most: no switch, no fade
  const Fade f = next_fade(*st, r);
  if (blend_at(f, now_ms_) < 1.0) w.est_ms += draw_cost(f.prev, w.o->model);
}

// The opacity of the representation fade `f` leads to, at time t_ms (1: no fade, or done).
double Planner::blend_at(const Fade& f, double t_ms) const {
  if (f.prev.kind == Kind::none || !(cfg_.transition_ms > 0.0f)) return 1.0;
  const double b = (t_ms - f.since_ms) / static_cast<double>(cfg_.transition_ms);
  return std::isfinite(b) ? std::clamp(b, 0.0, 1.0) : 1.0;
}

// The cross-fade (thesis 8.1) of an object shown last frame once it shows `rep` this frame.
// A switch starts at the previous frame, s (at most one budget back): the first frame it is seen
// already shows `rep` at dt/transition_ms (one starting now would draw `rep` at opacity 0 for a
// frame: its full cost for nothing). If the object was still fading at s, from `prev` to `cur` with
// `cur` at opacity b, going back to `prev` reverses that fade from where it stands (`prev` at 1 -
// b: no jump, and no full fade again: a tree drawn true with spare time for a frame or two and sent
// back to its impostor costs the frames it takes to return, not transition_ms with both drawn). A
// third representation fades from `cur` (what was fading out is dropped; keeping the more visible
// of the two instead cost 0.4-0.6 dB on thesis-23k-160: it drops the true tree more often).
Planner::Fade Planner::next_fade(const ObjState& st, const Representation& rep) const {
  if (rep == st.cur) return st.fade;
  if (!(cfg_.transition_ms > 0.0f)) return {};
  // No further back than one frame's budget: after a pause (a still camera draws no frames)
  // the previous frame is long past, and starting there would make the switch a hard swap.
  const double s =
      std::clamp(prev_now_ms_, now_ms_ - static_cast<double>(plan_.budget_ms), now_ms_);
  const double b = blend_at(st.fade, s);
  if (b < 1.0 && rep == st.fade.prev)
    return {st.cur, s - (1.0 - b) * static_cast<double>(cfg_.transition_ms)};
  return {st.cur, s};
}

// Protects what the object shows (its best fit, and what it fades from) before any eviction can
// happen. (protect() is idempotent; the shown impostor is usually the fit.)
void Planner::protect_shown(const Work& w, const ObjState* st) {
  if (!w.critical && w.fit.id != kNoEntry) cache_.protect(w.fit.id);
  if (!st || st->last_frame + 1 != frame_) return;
  if (st->cur.kind == Kind::impostor && st->cur.entry != w.fit.id) cache_.protect(st->cur.entry);
  if (st->fade.prev.kind == Kind::impostor) cache_.protect(st->fade.prev.entry);
}

float Planner::analyse(const FrameInput& in) {
  const std::size_t n = in.objects.size();
  work_.resize(n);
  // The analysis only reads per-object state: an id seen for the first time has none yet, which
  // it takes as the fresh state it is (never shown, nothing to fade from); the in-order pass
  // below creates it.
  struct alignas(64) Tally {  // one cache line each: both threads count every lookup
    LookupTally t;
  };
  std::array<Tally, 2> tally{};
  const std::function<void(std::size_t, std::size_t, int)> part = [&](std::size_t lo,
                                                                      std::size_t hi, int t) {
    LookupTally& mine = tally[static_cast<std::size_t>(t)].t;
    for (std::size_t i = lo; i < hi; ++i) analyse_one(in.objects[i], work_[i], mine);
  };
  // Then in order, on this thread: the yaw cache, protections, sums, candidates. Nothing here
  // changes what a later object's analysis finds, so alone this runs block by block, right
  // after each block's analysis, while its data is in cache; with the helper, after all of it.
  const bool gremm = cfg_.planner == PlannerKind::gremm;
  if (gremm) begin_candidates();
  near_.clear();
  double draw_ms = 0.0, unbaked_ms = 0.0;
  const auto post = [&](std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) {
      const Work& w = work_[i];
      if (finite3(w.o->centre)) {  // (a garbage position is drawn as it is: nothing to keep)
        ObjState* st = state_of(w.o->object);
        const float yaw = finite_or(w.o->yaw_deg, 0.0f);
        if (st && (!st->yaw_valid || st->yaw != yaw)) {
          st->yaw = yaw;
          st->cs = w.cos_yaw;  // computed by the analysis, which only reads the cache
          st->sn = w.sin_yaw;
          st->yaw_valid = true;
        }
        protect_shown(w, st);
      }
      draw_ms += static_cast<double>(w.est_ms);
      if (!w.critical && w.fit.id == kNoEntry) unbaked_ms += static_cast<double>(w.est_ms);
      if (!gremm) continue;
      // A near object is a candidate unless promote_near() takes it.
      if (!w.critical && w.in_view && w.d <= w.c * cfg_.near_true_factor)
        near_.push_back(static_cast<std::uint32_t>(i));
      else
        note_candidate(static_cast<std::uint32_t>(i));
    }
  };
  if (n >= kParallelObjects && cfg_.planner_threads >= 2 && start_helper()) {
    helper_->run(n, part);
    post(0, n);
  } else {
    for (std::size_t lo = 0; lo < n; lo += kAnalysisBlock) {
      const std::size_t hi = std::min(n, lo + kAnalysisBlock);
      part(lo, hi, 0);
      post(lo, hi);
    }
  }
  cache_.add_lookups(tally[0].t);
  cache_.add_lookups(tally[1].t);
  plan_.unbaked_draw_ms = static_cast<float>(unbaked_ms);
  return static_cast<float>(draw_ms);
}

// Near objects (in view, within near_true_factor * c, not critical): an impostor this close is
// stale again a frame or two after its bake (the perspective aspect, eq 5.12, changes fastest
// near d = c), so they are drawn true, nearest (in units of c) first, while the free time less
// the bake floor allows. One not drawn true last frame needs a margin of 5 % of the budget
// more, so a frame on the edge does not switch trees back and forth. The rest are candidates
// as usual. GREMM only: the baselines' rules have no budget (threshold, run beside GREMM at its
// own rate, would be given a budget it does not run at, and every near tree true with it).
float Planner::promote_near(float room, float floor_ms) {
  if (near_.empty()) return 0.0f;
  const auto rel = [this](std::uint32_t wi) { return work_[wi].d / std::max(work_[wi].c, 1e-6f); };
  std::sort(near_.begin(), near_.end(),
            [&](std::uint32_t a, std::uint32_t b) { return rel(a) < rel(b); });
  const float margin = 0.05f * plan_.budget_ms;
  float added = 0.0f;
  for (std::uint32_t wi : near_) {
    Work& w = work_[wi];
    const ObjState* st = state_of(w.o->object);
    const bool was_true = st && st->last_frame + 1 == frame_ &&
                          st->cur.kind == Kind::true_geometry && st->cur.lod == 0;
    const float before = w.est_ms;
    w.critical = true;
    estimate_draw(w, st);
    const float extra = w.est_ms - before;
    if (extra <= room - (was_true ? 0.0f : floor_ms + margin)) {
      room -= extra;
      added += extra;
      if (w.fit.id == kNoEntry)
        plan_.unbaked_draw_ms = std::max(0.0f, plan_.unbaked_draw_ms - before);
      continue;
    }
    w.critical = false;
    w.est_ms = before;
    note_candidate(wi);
  }
  return added;
}

bool Planner::start_helper() {
  if (!helper_ && !helper_failed_) {
    try {
      helper_ = std::make_unique<Helper>();
    } catch (const std::system_error&) {  // no thread to be had (a pids limit): plan alone
      helper_failed_ = true;
    }
  }
  return helper_ != nullptr;
}

float Planner::draw_cost(const Representation& r, std::uint32_t model) const {
  switch (r.kind) {
    case Kind::true_geometry:
      return cost_.true_ms(model, r.lod);
    case Kind::impostor:
      return cost_.quad_ms();
    case Kind::none:
      return 0.0f;
  }
  return 0.0f;
}

// --- selection -----------------------------------------------------------------------------------

float Planner::fresh_res(const Work& w) const {
  const int cls = cache_.class_for(w.ri_star);
  return gamma_res(static_cast<float>(cache_.texels_of(cls)), w.ri_star,
                   static_cast<float>(cache_.max_texels()));
}

float Planner::new_quality(const Work& w, int lod) const {
  return new_quality(w, lod, fresh_res(w));
}

float Planner::new_quality(const Work& w, int lod, float res) const {
  Aspects a;  // a fresh impostor: right direction and distance
  a.lod = gamma_lod(lod_quality_of(w.o->model, lod), w.ri_star, cfg_.k_lod_px);
  a.res = res;
  return object_quality(cfg_, a);
}

void Planner::push_options(std::uint32_t wi, float q_old, std::vector<Option>& options) const {
  const Work& w = work_[wi];
  // An object without an impostor is drawn true (coarsest LOD) unless baked: baking saves that
  // (unless another object's bake already serves it: served_by() counted that saving).
  const bool drawn_true = w.fit.id == kNoEntry && !(w.served_q > 0.0f);
  const float saved = drawn_true ? cost_.true_ms(w.o->model, w.lods - 1) - cost_.quad_ms() : 0.0f;
  // The greedy takes a line's options best ratio first and then marks the line done (or stops
  // if it does not fit), so only each line's best-ratio option can ever be taken.
  Option best;
  bool any = false;
  const float res = fresh_res(w);
  const float weight = option_weight(w, q_old);
  // A bake that leads the camera starts at up to lead_quality of a fresh one (lead_eye()): the
  // gain counted is what it is worth at least, so a new lead bake never replaces one as good.
  // (While the camera leads, every option is counted so, the few that lead_eye() finds no
  // point ahead for too: their gain is then understated by 1 - lead_quality.)
  const float lead_loss = leading() ? 1.0f - cfg_.lead_quality : 0.0f;
  for (int lod = 0; lod < w.lods; ++lod) {
    const float q_new = std::max(0.0f, new_quality(w, lod, res) - lead_loss);
    const float gain = q_new - q_old, benefit = gain * w.tau;
    if (!(gain > kMinGain) || !(benefit > 0.0f)) continue;
    const float time = cost_.bake_ms(w.o->model, lod) - saved;
    const Option o{
        gain * weight / std::max(time, 1e-6f), benefit, time, q_new, q_old, wi, lod, 1.0f};
    if (!any || o.ratio > best.ratio) best = o;
    any = true;
  }
  if (any) options.push_back(best);
}

float Planner::importance_weight(float tau) const {
  const float e = cfg_.importance_exponent;  // a square root by default
  return e == 1.0f ? tau : e == 0.5f ? std::sqrt(tau) : std::pow(tau, e);
}

float Planner::option_weight(const Work& w, float q_old) const {
  float weight = importance_weight(w.tau);
  if (min_scale_ > 0.0f && q_old - min_q_ < kWorstGap)
    weight += min_scale_ * std::exp(-kWorstSharpness * (q_old - min_q_));
  return weight;
}

// The rank's worst-object term (Config::worst_weight), gathered in the analysis's one pass over
// the objects: each non-critical object's quality (0 while it has no impostor) and weight. A
// lower quality rescales the soft minimum's sum to itself; what an object 0.4 past the lowest
// would add (e^-20) is left out, and so is what such terms shrink to.
void Planner::note_worst(float q, float tau) {
  worst_t_ += static_cast<double>(importance_weight(tau));
  if (q < worst_q_) {
    worst_z_ = worst_z_ * std::exp(static_cast<double>(-kWorstSharpness * (worst_q_ - q))) + 1.0;
    worst_q_ = q;
  } else if (q - worst_q_ < kWorstGap) {
    worst_z_ += std::exp(static_cast<double>(-kWorstSharpness * (q - worst_q_)));
  }
}

// Before the greedy: the scale that gives each option's weight worst_weight x (the sum of the
// weights) x its soft-min share (0 when off, or when every object is critical).
void Planner::weigh_worst() {
  min_scale_ = 0.0f;
  if (!(cfg_.worst_weight > 0.0f) || worst_q_ > 1.0f) return;
  min_q_ = worst_q_;
  min_scale_ = static_cast<float>(static_cast<double>(cfg_.worst_weight) * worst_t_ /
                                  std::max(worst_z_, 1.0));
}

// GREMM candidates, gathered while analysing (one pass over the objects): per impostor in use
// the object with the largest (1-q)*tau, and every object without an impostor (q_old = 0).
void Planner::begin_candidates() {
  options_.clear();
  used_entries_.clear();
  unbaked_.clear();
  worst_q_ = 2.0f;
  worst_t_ = 0.0;
  worst_z_ = 0.0;
  const std::size_t cap = cache_.index_capacity();
  if (entry_candidate_.size() < cap) {
    entry_candidate_.resize(cap, 0);
    entry_worst_.resize(cap, 0);
    entry_stamp_.resize(cap, 0);
  }
}

void Planner::note_candidate(std::uint32_t wi) {
  const Work& w = work_[wi];
  if (w.critical) return;
  if (cfg_.worst_weight > 0.0f) note_worst(w.fit.id == kNoEntry ? 0.0f : w.fit.quality, w.tau);
  if (w.fit.id == kNoEntry) {  // its options are pushed by select_gremm(), once weigh_worst() ran
    unbaked_.push_back(wi);
    return;
  }
  const std::uint32_t idx = cache_.index_of(w.fit.id);
  if (entry_stamp_[idx] != frame_) {
    entry_stamp_[idx] = frame_;
    entry_candidate_[idx] = wi;
    entry_worst_[idx] = wi;
    used_entries_.push_back(idx);
    return;
  }
  const Work& other = work_[entry_candidate_[idx]];
  if ((1.0f - w.fit.quality) * w.tau > (1.0f - other.fit.quality) * other.tau)
    entry_candidate_[idx] = wi;
  if (w.fit.quality < work_[entry_worst_[idx]].fit.quality) entry_worst_[idx] = wi;
}

// The impostor a bake for `w` at `lod` rendered from the camera would be, as the cache holds it.
CacheEntry Planner::fresh_entry(const Work& w, int lod) const {
  CacheEntry e;
  e.model = w.o->model;
  e.dir_model = w.vo;
  e.distance = w.d;
  e.lod = lod;
  e.lod_quality = lod_quality_of(w.o->model, lod);
  e.size_class = cache_.class_for(w.ri_star);
  e.texels = cache_.texels_of(e.size_class);
  return e;
}

// What a bake for `w` at `lod` saves besides its own draw. The objects of its model with no
// impostor that view it from within k_dir can use the new impostor, and rematch() gives it to
// them this frame: they are drawn as quads instead of true at their coarsest LOD. Notes them,
// with the quality the new impostor will give them, in serving_ for mark_served(). Scans at
// most `scan_left` objects in all, then saves nothing more (a frame of very many objects with
// no impostor is then planned as if each needed its own bake).
float Planner::served_by(const Work& w, int lod, std::size_t& scan_left) {
  serving_.clear();
  if (unbaked_.size() > scan_left) return 0.0f;
  scan_left -= unbaked_.size();
  const CacheEntry e = fresh_entry(w, lod);  // what the bake will insert (execute_bakes())
  float saved = 0.0f;
  for (std::size_t i = 0; i < unbaked_.size(); ++i) {
    const Work& p = work_[unbaked_[i]];
    if (&p == &w) {  // its own draw is in the option's time; it only leaves the list
      serving_.push_back({static_cast<std::uint32_t>(i), -1.0f});
      continue;
    }
    if (p.o->model != e.model) continue;
    const float q = cache_.quality_of(e, query_of(p));  // 0: outside k_dir, unusable for p
    if (!(q > 0.0f)) continue;
    serving_.push_back({static_cast<std::uint32_t>(i), q});
    saved += cost_.true_ms(p.o->model, p.lods - 1) - cost_.quad_ms();
  }
  return saved;
}

// The objects served_by() found are served: they leave unbaked_ (swap-removed from the back, so
// the indices noted stay valid), as does the baked object itself, and an option of theirs still in
// the heap is worth only what its bake adds to the served quality (select_gremm() re-evaluates it
// when it comes up).
void Planner::mark_served() {
  for (auto it = serving_.rbegin(); it != serving_.rend(); ++it) {
    Work& p = work_[unbaked_[it->index]];
    if (it->quality > 0.0f) p.served_q = std::max(p.served_q, it->quality);
    unbaked_[it->index] = unbaked_.back();
    unbaked_.pop_back();
  }
  serving_.clear();
}

void Planner::select_gremm(float free_ms, bool all_true) {
  weigh_worst();
  for (std::uint32_t wi : unbaked_) push_options(wi, 0.0f, options_);
  for (std::uint32_t idx : used_entries_) {
    const std::uint32_t wi = entry_candidate_[idx];
    push_options(wi, work_[wi].fit.quality, options_);
  }
  // The worst-object term also needs the worst users of each impostor as candidates.
  if (min_scale_ > 0.0f) {
    for (std::uint32_t idx : used_entries_) {
      const std::uint32_t wi = entry_worst_[idx];
      if (wi != entry_candidate_[idx]) push_options(wi, work_[wi].fit.quality, options_);
    }
  }
  const auto by_ratio = [](const Option& a, const Option& b) { return a.ratio < b.ratio; };
  // One option per line and at most max_bakes takes: only the best max_bakes can be reached.
  const auto reachable = static_cast<std::size_t>(cfg_.max_bakes_per_frame);
  if (options_.size() > reachable) {
    std::nth_element(options_.begin(), options_.begin() + static_cast<std::ptrdiff_t>(reachable),
                     options_.end(),
                     [](const Option& a, const Option& b) { return a.ratio > b.ratio; });
    options_.resize(reachable);
  }
  std::make_heap(options_.begin(), options_.end(), by_ratio);
  // The floor is only worth what it can save: drawing the objects that have no impostor. Once
  // every object has one, frames whose draws fill the budget get the forced bakes alone.
  // A frame drawn all true (select_all_true; free_ms is then what that leaves) bakes for the
  // frames after it, with no floor or forced bake: nothing it draws needs one.
  float remaining = all_true ? free_ms
                    : cfg_.min_bake_fraction > 0.0f
                        ? std::max(free_ms, std::min(cfg_.min_bake_fraction * plan_.budget_ms,
                                                     plan_.unbaked_draw_ms))
                        : free_ms;
  const auto max_bakes = static_cast<std::size_t>(cfg_.max_bakes_per_frame);
  const auto min_bakes =
      all_true ? std::size_t{0} : static_cast<std::size_t>(cfg_.min_bakes_per_frame);
  float spent = 0.0f;
  bool blocked = false;  // stopped at a bake that does not fit (rather than out of options)
  std::size_t scan_left = kMaxServedScan;
  while (!options_.empty() && chosen_.size() < max_bakes) {
    std::pop_heap(options_.begin(), options_.end(), by_ratio);
    const Option opt = options_.back();
    options_.pop_back();
    Work& w = work_[opt.work];
    if (w.chosen) continue;
    if (w.served_q > opt.q_old) {  // another bake serves it now: the option is worth less
      const std::size_t before = options_.size();
      push_options(opt.work, w.served_q, options_);
      if (options_.size() > before) std::push_heap(options_.begin(), options_.end(), by_ratio);
      continue;
    }
    // All true, a bake saves no draw this frame (the object is drawn true whatever happens).
    // Otherwise it also saves the true draws of the objects it will serve (served_by()).
    const float time =
        all_true ? cost_.bake_ms(w.o->model, opt.lod) : opt.time - served_by(w, opt.lod, scan_left);
    const bool forced = time > remaining;
    if (forced && chosen_.size() >= min_bakes) {  // the best no longer fits: stop
      blocked = true;
      break;
    }
    // Forced past the budget only for an object that needs it (the thesis's reason: poor
    // quality is worse than a slower frame); the next best ratio may.
    // (A bake it skips still does not fit: the time left waits for it, as below.)
    if (forced && opt.q_new - opt.q_old < cfg_.forced_min_gain) {
      blocked = true;
      continue;
    }
    chosen_.push_back({opt.work, opt.lod, opt.benefit, time, opt.q_new, forced});
    remaining -= time;
    spent += time;
    w.chosen = true;
    if (!all_true) mark_served();
  }
  // Spare is time no bake wants. Where the greedy stopped at a bake that did not fit, what is
  // left carries to the next frame, where that bake fits; only what the carry's bound would
  // lose is spare. Spent on trees drawn true, it cost bakes twice over: the time, and the
  // fade back to the impostor after (23k x 160 at 20 FPS: 20-30 % fewer bakes, 0.2-0.5 dB
  // over 4x4 blocks; docs/results.md, twenty-fifth run).
  const float left = std::max(0.0f, free_ms - spent);
  spare_ms_ = blocked ? std::max(0.0f, left - max_carry_out_ms()) : left;
}

// Spare time to true geometry: the free time the bakes left is spent on drawing the objects
// that gain most quality per millisecond true instead of as impostors (or true at a finer LOD
// than their fallback), so a loose budget buys a better picture instead of an early frame.
// Greedy by gain per millisecond like the bakes; a taken option is followed by the object's
// best step to a finer LOD from there (so plenty of time reaches LOD 0 through cheaper steps),
// and an option that does not fit is skipped (a cheaper one may), up to kMaxSkips in a row.
bool Planner::true_option(std::uint32_t wi, float q_cur, float cur_ms, int below_lod, float keep,
                          Option& out) const {
  const Work& w = work_[wi];
  bool any = false;
  for (int lod = 0; lod < below_lod; ++lod) {
    const float q = gamma_lod(lod_quality_of(w.o->model, lod), w.ri_star, cfg_.k_lod_px);
    const float gain = (q - q_cur) * w.tau;
    if (!(q - q_cur > kMinGain) || !(gain > 0.0f)) continue;
    const float time = std::max(cost_.true_ms(w.o->model, lod) - cur_ms, 1e-6f);
    const Option o{keep * gain / time, gain, time, q, q_cur, wi, lod, keep};
    if (!any || o.ratio > out.ratio) out = o;
    any = true;
  }
  return any;
}

void Planner::select_spare_true() {
  float spare = cfg_.spare_true_fraction * spare_ms_;
  if (!(spare > 0.0f)) return;
  constexpr int kMaxSkips = 16;
  options_.clear();
  for (std::uint32_t wi = 0; wi < work_.size(); ++wi) {
    Work& w = work_[wi];
    if (w.critical || w.baked || !w.in_view) continue;
    rematch(w);  // this frame's bakes may serve it already
    const bool has_impostor = w.fit.id != kNoEntry;
    const int fallback_lod = w.lods - 1;
    const float q_cur = has_impostor ? w.fit.quality
                                     : gamma_lod(lod_quality_of(w.o->model, fallback_lod),
                                                 w.ri_star, cfg_.k_lod_px);
    if (!(1.0f - q_cur > kMinGain)) continue;
    const float cur_ms = has_impostor ? cost_.quad_ms() : cost_.true_ms(w.o->model, fallback_lod);
    const ObjState* st = state_of(w.o->object);
    // Drawn true last frame other than as the coarsest-LOD fallback (with spare time, or
    // critical then): keeping it so is what avoids churn.
    const bool kept = st && st->last_frame + 1 == frame_ && st->cur.kind == Kind::true_geometry &&
                      (has_impostor || st->cur.lod < fallback_lod);
    Option o;
    if (true_option(wi, q_cur, cur_ms, has_impostor ? w.lods : fallback_lod,
                    kept ? cfg_.spare_true_keep : 1.0f, o))
      options_.push_back(o);
  }
  const auto by_ratio = [](const Option& a, const Option& b) { return a.ratio < b.ratio; };
  std::make_heap(options_.begin(), options_.end(), by_ratio);
  int skips = 0;
  while (!options_.empty() && skips < kMaxSkips) {
    std::pop_heap(options_.begin(), options_.end(), by_ratio);
    const Option opt = options_.back();
    options_.pop_back();
    if (opt.time > spare) {
      ++skips;
      continue;
    }
    skips = 0;
    spare -= opt.time;
    Work& w = work_[opt.work];
    w.true_lod = opt.lod;
    // The next step from here, if any, competes with everything else.
    Option next;
    if (true_option(opt.work, opt.q_new, cost_.true_ms(w.o->model, opt.lod), opt.lod, opt.keep,
                    next)) {
      options_.push_back(next);
      std::push_heap(options_.begin(), options_.end(), by_ratio);
    }
  }
}

// The whole view true when it fits (Config::all_true_fraction): what drawing every non-critical
// object in view true at LOD 0 adds to the analysed draws (an impostor's quad, or the
// fallback's coarsest LOD, replaced) against the free time. Bakes would only buy impostors that
// this frame does not need; objects outside the view keep theirs.
bool Planner::select_all_true(float free_ms, float& extra) {
  const float limit = (last_all_true_ ? 1.0f : cfg_.all_true_fraction) * free_ms;
  last_all_true_ = false;
  extra = 0.0f;
  if (!(cfg_.all_true_fraction > 0.0f) || !(free_ms > 0.0f)) return false;
  std::size_t shown = 0;
  for (const Work& w : work_) {
    if (w.critical || !w.in_view) continue;
    // Not on a guess: at start-up the initial estimate makes any view look cheap, and a frame
    // drawn all true on it bakes too little for the frames after it (they show stale shared
    // impostors). The first frames bake as usual and measure.
    const std::optional<float> lod0_ms = cost_.measured_true_ms(w.o->model, 0);
    if (!lod0_ms) return false;
    const float now =
        w.fit.id != kNoEntry ? cost_.quad_ms() : cost_.true_ms(w.o->model, w.lods - 1);
    extra += *lod0_ms - now;
    if (!(extra <= limit)) return false;  // a large view stops here, not after every object
    ++shown;
  }
  if (shown == 0) return false;
  for (Work& w : work_)
    if (!w.critical && w.in_view) w.true_lod = 0;
  last_all_true_ = plan_.all_true = true;
  return true;
}

void Planner::select_threshold() {
  std::vector<std::uint32_t> over;
  for (std::uint32_t wi = 0; wi < work_.size(); ++wi) {
    const Work& w = work_[wi];
    if (w.critical) continue;
    if (w.fit.id == kNoEntry || 1.0f - w.fit.quality > cfg_.threshold_error) over.push_back(wi);
  }
  // No budget; only the safety cap, most important objects first.
  const auto cap = std::min(over.size(), static_cast<std::size_t>(cfg_.max_bakes_per_frame));
  std::partial_sort(over.begin(), over.begin() + static_cast<std::ptrdiff_t>(cap), over.end(),
                    [&](std::uint32_t a, std::uint32_t b) { return work_[a].tau > work_[b].tau; });
  for (std::size_t i = 0; i < cap; ++i) {
    Work& w = work_[over[i]];
    const float q_new = new_quality(w, 0);
    const float q_old = w.fit.id == kNoEntry ? 0.0f : w.fit.quality;
    chosen_.push_back(
        {over[i], 0, (q_new - q_old) * w.tau, cost_.bake_ms(w.o->model, 0), q_new, false});
    w.chosen = true;
  }
}

void Planner::select_roundrobin() {
  // The next N objects after the cursor, in object-id order, wrapping around.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> keyed;  // (distance after cursor, work)
  for (std::uint32_t wi = 0; wi < work_.size(); ++wi) {
    if (work_[wi].critical) continue;
    const std::uint32_t id = work_[wi].o->object;
    keyed.emplace_back(rr_started_ ? id - rr_cursor_ - 1u : id, wi);
  }
  const auto n = std::min({keyed.size(), static_cast<std::size_t>(cfg_.roundrobin_per_frame),
                           static_cast<std::size_t>(cfg_.max_bakes_per_frame)});
  std::partial_sort(keyed.begin(), keyed.begin() + static_cast<std::ptrdiff_t>(n), keyed.end());
  for (std::size_t i = 0; i < n; ++i) {
    Work& w = work_[keyed[i].second];
    const float q_new = new_quality(w, 0);
    const float q_old = w.fit.id == kNoEntry ? 0.0f : w.fit.quality;
    chosen_.push_back(
        {keyed[i].second, 0, (q_new - q_old) * w.tau, cost_.bake_ms(w.o->model, 0), q_new, false});
    w.chosen = true;
    rr_cursor_ = w.o->object;
    rr_started_ = true;
  }
}

// --- execution -----------------------------------------------------------------------------------

void Planner::execute_bakes(Device& dev) {
  for (const Chosen& ch : chosen_) {
    Work& w = work_[ch.work];
    const FitQuery q = query_of(w);
    if (bakes_this_frame_ > 0) {  // an impostor baked earlier this frame may already fit
      const Fit now = cache_.best_fit(q);
      const CacheEntry* fresh = cache_.get(now.id);
      if (fresh && fresh->baked_frame == cache_.frame() && now.quality >= ch.q_new - kMinGain) {
        w.fit = now;
        continue;
      }
    }
    NewEntry ne;
    ne.model = w.o->model;
    ne.dir_model = w.vo;
    ne.distance = w.d;
    ne.lod = ch.lod;
    ne.lod_quality = lod_quality_of(w.o->model, ch.lod);
    ne.size_class = cache_.class_for(w.ri_star);
    ne.now_ms = now_ms_;
    const glm::vec3 eye = lead_eye(w, ch.lod, ne.dir_model, ne.distance);
    const auto t_dev = Clock::now();  // the device's time is the bake's, not planning overhead
    const EntryId id = cache_.insert(dev, ne);
    device_ms_ += ms_since(t_dev);
    if (id == kNoEntry) {
      ++plan_.failed_bakes;
      continue;
    }
    const CacheEntry* inserted = cache_.get(id);
    if (!inserted) {  // cannot happen (insert returned it), but never dereference null
      ++plan_.failed_bakes;
      continue;
    }
    const CacheEntry& e = *inserted;
    BakeRequest req;
    req.entry = id;
    req.object = w.o->object;
    req.model = w.o->model;
    req.lod = ch.lod;
    req.size_class = e.size_class;
    req.texels = e.texels;
    req.eye_world = eye;
    req.target_world = w.o->centre;
    req.dir_model = e.dir_model;
    req.distance = e.distance;
    req.radius = w.o->radius;
    req.height = w.o->height;
    req.yaw_deg = w.o->yaw_deg;
    const auto t_bake = Clock::now();
    dev.bake(req, e.slot);
    device_ms_ += ms_since(t_bake);
    fresh_entries_.push_back(id);
    const float est = cost_.bake_ms(w.o->model, ch.lod);
    plan_.bakes.push_back({req, w.fit.id, ch.benefit, est, ch.forced});
    plan_.est_bake_ms += est;
    if (ch.forced) ++plan_.forced_bakes;
    ++bakes_this_frame_;
    if (w.fit.id != kNoEntry) {
      const std::uint32_t old = cache_.index_of(w.fit.id);
      if (entry_replacement_.size() <= old) {
        entry_replacement_.resize(cache_.index_capacity(), kNoEntry);
        replacement_stamp_.resize(cache_.index_capacity(), 0);
      }
      entry_replacement_[old] = id;
      replacement_stamp_[old] = frame_;
    }
    w.fit = Fit{id, cache_.quality_of(id, q)};
    w.baked = true;
  }
}

// Where a bake for `w` at `lod` is rendered from (Config::lead_max_ms): ahead of the camera
// along its velocity, lead_max_ms or less, so the impostor seen from the camera now keeps about
// lead_quality of a fresh one. Writes the direction (model space) and distance it is rendered
// at, which the cache then holds as vr and dr. The camera itself (and the entry as it was) when
// there is no lead, or no point ahead passes the probes.
glm::vec3 Planner::lead_eye(const Work& w, int lod, glm::vec3& dir_model, float& distance) const {
  const auto view_from = [&](glm::vec3 eye, glm::vec3& vo, float& d) {
    const glm::vec3 to_viewer = eye - w.o->centre;
    d = glm::length(to_viewer);
    if (!(d > w.c * cfg_.critical_distance_factor) || !(d < 3.0e38f)) return false;
    vo = to_model(to_viewer / d, w.cos_yaw, w.sin_yaw);
    return true;
  };
  if (!leading()) return cam_.position;
  const CacheEntry e = fresh_entry(w, lod);
  FitQuery probe = query_of(w);
  const float q_now = cache_.quality_of(e, probe);
  const float allowed = 1.0f - cfg_.lead_quality;
  // The loss is about linear in the lead for small steps, and the aspects saturate at 0 past
  // their tolerance: so the lead is scaled to the loss seen at it until that is about what is
  // allowed, and halved where it would come too near (a few probes; it only shrinks).
  float frac = 1.0f;
  for (int probes = 0; probes < 6; ++probes) {
    const glm::vec3 eye = cam_.position + lead_step_ * frac;
    FitQuery at = probe;
    if (!view_from(eye, at.vo, at.distance)) {
      frac *= 0.5f;
      continue;
    }
    const float loss = q_now - cache_.quality_of(e, at);
    if (!(loss > 1.1f * allowed)) {  // the point ahead, probed: its view is the entry's
      dir_model = at.vo;
      distance = at.distance;
      return eye;
    }
    frac *= allowed / loss;
  }
  return cam_.position;
}

// After the bakes: an object on a re-rendered impostor takes the new one if it fits it better
// (else keeps the best old one); an object with none may find one of this frame's new ones.
// Once per object: select_spare_true() asks first for the objects it considers, assign() for
// every object.
inline void Planner::rematch(Work& w) const {
  if (bakes_this_frame_ == 0 || w.critical || w.baked || w.rematched) return;
  w.rematched = true;
  if (w.fit.id == kNoEntry) {
    const FitQuery q = query_of(w);
    for (EntryId nid : fresh_entries_) {
      const float qn = cache_.quality_of(nid, q);
      if (qn > w.fit.quality) w.fit = Fit{nid, qn};
    }
    return;
  }
  // Usually nothing was re-rendered for this object's impostor: check that before anything else.
  const std::uint32_t idx = cache_.index_of(w.fit.id);
  if (idx >= replacement_stamp_.size() || replacement_stamp_[idx] != frame_) return;
  const EntryId nid = entry_replacement_[idx];
  const float qn = cache_.quality_of(nid, query_of(w));
  if (qn > w.fit.quality) w.fit = Fit{nid, qn};
}

// --- output ----------------------------------------------------------------------------------

void Planner::assign() {
  SceneQuality sq;
  double draw_ms = 0.0;
  plan_.draws.resize(work_.size());
  for (std::size_t i = 0; i < work_.size(); ++i) {
    Work& w = work_[i];
    rematch(w);
    Representation rep;
    DrawItem& d = plan_.draws[i];
    d = DrawItem{};
    d.object = w.o->object;
    d.importance = w.tau;
    d.critical = w.critical;
    d.view_dir_model = w.vo;
    if (w.critical) {
      rep = {Kind::true_geometry, 0, kNoEntry};
      d.quality = lod_quality_of(w.o->model, 0);
      ++plan_.critical;
    } else if (w.true_lod >= 0) {
      rep = {Kind::true_geometry, w.true_lod, kNoEntry};
      d.quality = gamma_lod(lod_quality_of(w.o->model, w.true_lod), w.ri_star, cfg_.k_lod_px);
      if (w.fit.id != kNoEntry) cache_.touch(w.fit.id);  // kept warm for when the time is gone
      ++plan_.spare_true;
    } else if (w.fit.id != kNoEntry) {
      rep = {Kind::impostor, 0, w.fit.id};
      d.quality = w.fit.quality;
      if (const CacheEntry* e = cache_.get(w.fit.id)) d.render_dir_model = e->dir_model;
      cache_.touch(w.fit.id);
      ++plan_.impostors;
    } else {
      rep = {Kind::true_geometry, w.lods - 1, kNoEntry};
      d.quality = gamma_lod(lod_quality_of(w.o->model, w.lods - 1), w.ri_star, cfg_.k_lod_px);
      d.fallback = true;
      ++plan_.fallbacks;
    }
    if (rep.kind == Kind::true_geometry) ++plan_.true_draws;
    d.current = rep;
    sq.add(d.quality, w.tau);
    draw_ms += static_cast<double>(draw_cost(rep, w.o->model));
    ObjState* st = state_of(w.o->object);
    if (!st) continue;
    const bool continuing = st->last_frame + 1 == frame_ && st->last_frame != 0;
    if (!continuing) {
      st->fade = {};
    } else if (!(st->cur == rep)) {  // (the common case, no switch, keeps its fade as it is)
      st->fade = next_fade(*st, rep);
    }
    st->cur = rep;
    st->last_frame = frame_;
    st->over_run = next_over_run(w, rep, d, continuing ? st->over_run : 0);
    Representation& prev = st->fade.prev;
    if (prev.kind == Kind::impostor && !cache_.valid(prev.entry)) prev = {};
    if (prev.kind != Kind::none) {
      d.blend = static_cast<float>(blend_at(st->fade, now_ms_));
      if (d.blend >= 1.0f) {
        prev = {};
      } else {
        d.previous = prev;
        draw_ms += static_cast<double>(draw_cost(prev, w.o->model));
        if (prev.kind == Kind::impostor) cache_.touch(prev.entry);
      }
    }
  }
  plan_.est_draw_ms = static_cast<float>(draw_ms);
  plan_.scene_quality = sq.value(cfg_);
  plan_.quality_min = sq.min();
  plan_.quality_mean = sq.mean();
}

// The failure rule's count for an object shown as `rep` (Config::failure_frames): one more for
// an impostor failure_angle_deg or more off (as Metrics tells a failure), kept while it is drawn
// true because it was guarded (so it does not go back to such an impostor the frame after, and
// flicker), 0 otherwise.
std::uint16_t Planner::next_over_run(const Work& w, const Representation& rep, const DrawItem& d,
                                     std::uint16_t run) const {
  if (!failure_rule_) return 0;
  if (rep.kind == Kind::impostor) {
    return at_failure_angle_(w.vo, d.render_dir_model)
               ? static_cast<std::uint16_t>(std::min<int>(run + 1, 0xffff))
               : 0;
  }
  return w.guarded && !w.critical ? run : 0;
}

float Planner::carry_in(const FrameInput& in, float budget) const {
  if (!has_prev_) return 0.0f;
  const float max_carry = cfg_.carry_max_fraction * budget;
  if (std::isfinite(in.last_frame_ms) && in.last_frame_ms > 0.0f) {
    // An integrator: the carry the last frame was given, plus what it saved (or overran)
    // against its budget; one frame's share is bounded, so a stall is forgiven, not repaid.
    const float max_debt = std::max(cfg_.debt_max_fraction, cfg_.carry_max_fraction) * budget;
    const float step = std::clamp(last_budget_ - in.last_frame_ms, -max_carry, max_carry);
    return std::clamp(last_carry_in_ + step, -max_debt, max_carry);
  }
  return std::clamp(last_carry_out_, 0.0f, max_carry);
}

float Planner::max_carry_out_ms() const {
  return cfg_.carry_max_fraction * plan_.budget_ms;
}

void Planner::finish_accounting(float charged_overhead) {
  plan_.charged_overhead_ms = charged_overhead;
  plan_.planned_ms = charged_overhead + plan_.est_draw_ms + plan_.est_bake_ms;
  const float left = plan_.budget_ms + plan_.carry_in_ms - plan_.planned_ms;
  plan_.carry_out_ms = std::clamp(left, 0.0f, max_carry_out_ms());
}

float Planner::reckoning_frames(bool sampled, double camera_ms, float budget_ms) const {
  // Eq 5.4's psi is the camera's motion over one frame, and the secondary view k of them on.
  // Given the camera's sample times, that is its velocity between samples times k frames of
  // the budget: a frame's motion seen between frames swings with how many samples fell between
  // them (two, then three) and with the frames' own jitter, which the view k frames on does not
  // have. Without sample times (camera_ms = now_ms), the thesis's psi.
  const float k = cfg_.dead_reckoning_k;
  const double sample_dt = camera_ms - prev_camera_ms_;
  if (!sampled || !(sample_dt > 0.0) || !(budget_ms > 0.0f)) return k;
  const double scaled = static_cast<double>(k) * (static_cast<double>(budget_ms) / sample_dt);
  return std::isfinite(scaled) ? static_cast<float>(std::min(scaled, kMaxReckoningFrames)) : k;
}

const FramePlan& Planner::plan(const FrameInput& in, Device& dev) {
  const auto t0 = Clock::now();
  if (frame_ > 0) cache_.end_frame();
  ++frame_;
  now_ms_ = std::isfinite(in.now_ms) ? in.now_ms : now_ms_;
  {  // reset the plan but keep its buffers
    std::vector<DrawItem> draws = std::move(plan_.draws);
    std::vector<BakeItem> bakes = std::move(plan_.bakes);
    bakes.clear();  // draws are overwritten element by element in assign()
    plan_ = FramePlan{};
    plan_.draws = std::move(draws);
    plan_.bakes = std::move(bakes);
  }
  plan_.frame = frame_;
  fresh_entries_.clear();
  chosen_.clear();
  bakes_this_frame_ = 0;
  spare_ms_ = 0.0f;
  device_ms_ = 0.0f;

  cam_ = make_frame(in.camera);
  const bool sampled = in.camera_ms && std::isfinite(*in.camera_ms);
  const double camera_ms = sampled ? *in.camera_ms : now_ms_;
  const float budget = std::isfinite(in.budget_ms) ? std::clamp(in.budget_ms, 0.0f, 1e6f) : 0.0f;
  sec_differs_ = false;
  if (has_prev_ && cfg_.ws > 0.0f) {
    const Camera sec =
        secondary_view(prev_camera_, in.camera, reckoning_frames(sampled, camera_ms, budget));
    sec_differs_ = sec.position != in.camera.position || sec.forward != in.camera.forward ||
                   sec.up != in.camera.up;
    sec_cam_ = make_frame(sec);
  }
  lead_step_ = glm::vec3(0.0f);
  {  // Bakes lead the camera while it moves steadily (GREMM's: the baselines render from the
     // camera, as they were published). A jump, a start or a sharp turn has no lead; nor has a
     // frame with the last frame's sample of the camera, whose velocity is then kept for the
     // next sample (a sample's time that does not advance, with the camera moved: none).
    const bool same_sample =
        has_prev_ && camera_ms == prev_camera_ms_ && in.camera.position == prev_camera_.position;
    const glm::vec3 vel = has_prev_ && camera_ms > prev_camera_ms_
                              ? (in.camera.position - prev_camera_.position) /
                                    static_cast<float>(camera_ms - prev_camera_ms_)
                              : glm::vec3(0.0f);
    const glm::vec3 change = vel - last_velocity_;
    if (cfg_.planner == PlannerKind::gremm && cfg_.lead_max_ms > 0.0f && finite3(vel) &&
        glm::dot(change, change) <= kSteadyMotion * kSteadyMotion * glm::dot(vel, vel) &&
        finite3(vel * cfg_.lead_max_ms))
      lead_step_ = vel * cfg_.lead_max_ms;
    if (!same_sample) last_velocity_ = finite3(vel) ? vel : glm::vec3(0.0f);
  }
  plan_.leading = glm::dot(lead_step_, lead_step_) > 1e-12f;
  plan_.budget_ms = budget;
  plan_.carry_in_ms = carry_in(in, budget);

  float draw_ms = analyse(in);
  const float analysis_ms = ms_since(t0);
  const float charged = cfg_.ignore_overhead ? 0.0f : analysis_ms + tail_ema_ms_;
  plan_.free_ms = budget + plan_.carry_in_ms - charged - draw_ms;
  const float near_ms = promote_near(plan_.free_ms, cfg_.min_bake_fraction * budget);
  draw_ms += near_ms;
  plan_.free_ms -= near_ms;
  plan_.floor_bound = budget - charged - draw_ms < 0.0f;

  const auto t_tail = Clock::now();
  switch (cfg_.planner) {
    case PlannerKind::gremm:
      if (float extra = 0.0f; select_all_true(plan_.free_ms, extra))
        select_gremm(plan_.free_ms - extra, /*all_true=*/true);
      else
        select_gremm(plan_.free_ms, /*all_true=*/false);
      break;
    case PlannerKind::threshold:
      select_threshold();
      break;
    case PlannerKind::roundrobin:
      select_roundrobin();
      break;
  }
  execute_bakes(dev);
  if (cfg_.planner == PlannerKind::gremm && !plan_.all_true) select_spare_true();
  assign();
  finish_accounting(charged);
  // The tail's own time: without the device calls, whose cost the bakes' learned phi carries.
  const float tail_ms = std::max(0.0f, ms_since(t_tail) - device_ms_);
  tail_ema_ms_ = tail_ema_ms_ == 0.0f
                     ? tail_ms
                     : (1.0f - cfg_.overhead_ema_k) * tail_ema_ms_ + cfg_.overhead_ema_k * tail_ms;
  plan_.overhead_ms = std::max(0.0f, ms_since(t0) - device_ms_);

  prev_camera_ = in.camera;
  prev_now_ms_ = now_ms_;
  prev_camera_ms_ = camera_ms;
  has_prev_ = true;
  last_budget_ = budget;
  last_carry_in_ = plan_.carry_in_ms;
  last_carry_out_ = plan_.carry_out_ms;
  return plan_;
}

}  // namespace canopy::impostor
