#include "stream/render_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <unordered_map>

#include "codec/jpeg.hpp"
#include "engine/engine.hpp"
#include "gl/readback.hpp"
#include "gl/shader.hpp"

namespace canopy::stream {

namespace {

double ms_between(std::int64_t a_us, std::int64_t b_us) { return double(b_us - a_us) / 1000.0; }

scene::Camera to_camera(const protocol::CameraPose& p) {
  scene::Camera c;
  c.pos = glm::vec3(float(p.pos[0]), float(p.pos[1]), float(p.pos[2]));
  c.yaw = float(p.yaw);
  c.pitch = float(p.pitch);
  c.fov = float(p.fov);
  return c;
}

// True when the view and projection the engine will build from this camera are finite (the
// view matrix carries the position). Defence in depth: the protocol layer already rejects
// non-finite and out-of-range poses.
bool finite_camera(const scene::Camera& c, float aspect) {
  const glm::mat4 v = c.view(), p = c.projection(aspect, engine::kNearPlane, engine::kFarPlane);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      if (!std::isfinite(v[i][j]) || !std::isfinite(p[i][j])) return false;
  return true;
}

constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

std::uint32_t clamp_u32(double v) { return v <= 0 ? 0u : v >= 4e9 ? 4000000000u : std::uint32_t(v); }

// A moving frame is planned for this fraction of its period. The planner's carry holds the
// mean frame time on its budget, and a schedule with no slack at all loses time to every
// overrun it forgives (stalls, debt past the carry's bound): measured on the default forest at
// 800x600, 1 % of slack took the median stream from 29.93 to 30.04 frames/s with the same
// scene quality (docs/results.md, sixteenth run).
constexpr double kMovingBudgetFraction = 0.99;

struct ViewState {
  engine::View view;
  float last_frame_ms = 0.0f;  // render + readback, plus the loop's own time before the next
  scene::Camera last_good;     // the last pose that passed finite_camera
};

}  // namespace

RenderLoop::RenderLoop(const engine::Forest& forest, const impostor::Config& cfg, Hub& hub,
                       ServerMetrics& metrics, const RenderConfig& rc)
    : forest_(forest), cfg_(cfg), hub_(hub), metrics_(metrics), rc_(rc) {
  rc_.render_threads = std::max(1, rc_.render_threads);
  metrics_.render_threads(rc_.render_threads);
}

RenderLoop::~RenderLoop() { stop(); }

bool RenderLoop::start(std::string& error) {
  for (int i = 0; i < rc_.render_threads; ++i)
    render_threads_.emplace_back([this, i] { render_main(i); });
  std::unique_lock lock(state_mu_);
  state_cv_.wait(lock, [&] { return ready_ + failed_ == rc_.render_threads; });
  if (failed_ > 0) {
    error = start_error_;
    lock.unlock();
    stop();
    return false;
  }
  lock.unlock();
  for (int i = 0; i < std::max(1, rc_.encoder_threads); ++i) encoders_.emplace_back([this] { encode_main(); });
  return true;
}

void RenderLoop::stop() {
  {
    std::lock_guard lock(job_mu_);  // under the queue lock: no encoder can miss the wake-up
    stop_ = true;
  }
  hub_.notify_render();
  job_cv_.notify_all();
  for (auto& t : render_threads_)
    if (t.joinable()) t.join();
  render_threads_.clear();
  for (auto& t : encoders_)
    if (t.joinable()) t.join();
  encoders_.clear();
  std::lock_guard lock(job_mu_);
  jobs_.clear();
}

std::string RenderLoop::gl_renderer() const {
  std::lock_guard lock(state_mu_);
  return gl_renderer_;
}

void RenderLoop::assign_threads(const std::vector<std::shared_ptr<Session>>& sessions, int index,
                                std::vector<std::uint64_t>& given_away) {
  std::lock_guard assign(assign_mu_);
  std::vector<int> load(std::size_t(rc_.render_threads), 0);
  std::vector<Session*> unassigned, mine;
  for (const auto& s : sessions) {
    std::lock_guard lock(s->mu);
    if (s->closed) continue;
    if (s->render_thread >= 0 && s->render_thread < rc_.render_threads) {
      ++load[std::size_t(s->render_thread)];
      if (s->render_thread == index) mine.push_back(s.get());
    } else {
      unassigned.push_back(s.get());
    }
  }
  bool changed = false;
  for (Session* s : unassigned) {
    const auto least = std::min_element(load.begin(), load.end());
    ++*least;
    std::lock_guard lock(s->mu);
    s->render_thread = int(least - load.begin());
    changed = true;
  }
  // Sessions leave unevenly: a thread two or more sessions above the least loaded one gives
  // one of its own away, between its frames (so no frame of it is being drawn). The session
  // starts over on the other thread (a new view; its impostors are baked again there).
  const auto least = std::min_element(load.begin(), load.end());
  if (!mine.empty() && load[std::size_t(index)] - *least >= 2) {
    Session* s = mine.back();
    std::lock_guard lock(s->mu);
    s->render_thread = int(least - load.begin());
    given_away.push_back(s->id);
    changed = true;
  }
  if (changed && rc_.render_threads > 1) hub_.notify_render();  // the others may be asleep
}

// ---- render threads ----
void RenderLoop::render_main(int index) {
  auto ctx = gl::Context::create(
      {.platform = rc_.platform, .own_display = rc_.render_threads > 1, .debug = false});
  std::unique_ptr<engine::Engine> eng;
  std::string err;
  if (ctx) {
    eng = std::make_unique<engine::Engine>(forest_);
    if (!eng->init(cfg_, err)) eng.reset();
  } else {
    err = ctx.error();
  }
  {
    std::lock_guard lock(state_mu_);
    ++(eng ? ready_ : failed_);
    if (!eng && start_error_.empty()) start_error_ = err;
    if (ctx && gl_renderer_.empty()) gl_renderer_ = ctx->info().renderer;
  }
  state_cv_.notify_all();
  if (!eng) return;

  std::unordered_map<std::uint64_t, ViewState> views;
  std::map<std::pair<int, int>, gl::Framebuffer> fbs;
  std::int64_t next_cache_report = 0;
  // The loop's own time between frames (choosing a session, snapshots, hand-offs) is charged
  // to the frame before it, so the planner's carry sees every millisecond of the render
  // thread's period but the waits: without it the stream ran 0.2 ms a frame behind its schedule.
  std::int64_t prev_end = -1, waited_us = 0;
  std::uint64_t prev_id = 0;
  std::uint64_t seen = 0;  // Hub::wait_render's count for this thread
  std::vector<std::uint64_t> given_away;

  while (!stop_) {
    const auto sessions = hub_.snapshot();
    given_away.clear();
    assign_threads(sessions, index, given_away);
    for (const std::uint64_t id : given_away) views.erase(id);
    // Forget views of sessions that left (their impostors stay in this thread's cache).
    for (auto it = views.begin(); it != views.end();) {
      const bool live = std::any_of(sessions.begin(), sessions.end(), [&](const auto& s) { return s->id == it->first; });
      it = live ? std::next(it) : views.erase(it);
    }
    if (fbs.size() > 8) fbs.clear();  // many sizes seen: start over rather than hoard memory

    // Earliest deadline first.
    const std::int64_t now = now_us();
    std::shared_ptr<Session> best;
    FrameKind best_kind = FrameKind::none;
    std::int64_t best_due = 0, wake = now + 100'000;
    // The two earliest frames due (now or later): best's is the first, and its latch may wait
    // only until the other's.
    std::int64_t first_due = kNever, other_due = kNever;
    // The frame rate the moving sessions want in all: the render thread's time is theirs to
    // share (planned_fps).
    double moving_fps = 0.0;
    bool best_moving = false;
    for (const auto& s : sessions) {
      std::lock_guard lock(s->mu);
      if (s->closed || s->render_thread != index) continue;
      const bool moving = s->pacer.moving(now);
      if (moving) moving_fps += s->pacer.target_fps();
      const Decision d = s->pacer.decide(now);
      if (d.kind != FrameKind::none) {
        other_due = std::min(other_due, std::max(first_due, d.due_us));
        first_due = std::min(first_due, d.due_us);
      }
      if (d.kind != FrameKind::none && d.due_us <= now) {
        if (!best || d.due_us < best_due)
          best = s, best_kind = d.kind, best_due = d.due_us, best_moving = moving;
      } else if (d.due_us >= 0) {
        wake = std::min(wake, d.due_us);
      }
    }
    if (now >= next_cache_report) {
      // This thread's cache, shared by its sessions' planners; the gauges sum every thread's.
      const auto cs = eng->cache().stats();
      metrics_.cache(index, {cs.bytes, cs.entries, eng->atlas_bytes(), cs.budget_bytes});
      next_cache_report = now + 1'000'000;
    }
    if (!best) {
      const std::int64_t w0 = now_us();
      hub_.wait_render(wake, seen);
      waited_us += now_us() - w0;
      continue;
    }

    // Snapshot what to draw; the Pacer counts the frame as in the pipeline from now on.
    Job job;
    protocol::CameraPose pose;
    double camera_t_ms = 0.0;
    protocol::EffectiveSettings set;
    const std::int64_t t0 = now_us();
    if (prev_end >= 0) {
      const auto pit = views.find(prev_id);
      const std::int64_t overhead = t0 - prev_end - waited_us;
      if (pit != views.end() && overhead > 0)
        pit->second.last_frame_ms += float(overhead) / 1000.0f;
    }
    waited_us = 0;
    {
      std::lock_guard lock(best->mu);
      pose = best->pose;
      camera_t_ms = best->camera_t_ms;
      set = best->settings;
      best->pacer.on_render_start(best_kind, t0);
      job.render_no = ++best->render_no;
      job.header.camera_seq = best->camera_seq;
      job.header.recv_us = best->camera_recv_us;
      job.quality = best_kind == FrameKind::refined ? set.quality : std::min(set.quality, best->moving_quality);
    }
    auto vit = views.find(best->id);
    if (vit == views.end()) vit = views.emplace(best->id, ViewState{eng->make_view(), 0.0f, forest_.layout().spawn()}).first;
    auto fit = fbs.find({set.width, set.height});
    if (fit == fbs.end()) fit = fbs.emplace(std::make_pair(set.width, set.height), gl::Framebuffer(set.width, set.height)).first;

    const bool refined = best_kind == FrameKind::refined;
    const float aspect = float(set.width) / float(set.height);
    engine::FrameRequest req;
    req.camera = to_camera(pose);
    if (finite_camera(req.camera, aspect)) {
      vit->second.last_good = req.camera;
      // Frames take the newest of the client's cameras: the lead's velocity is taken between
      // their samples, not between frames (one frame may see two cameras arrive, the next
      // three): at the client's time `t` where it sends one (exact, whatever the network's
      // jitter), else at their arrival. (A client that sends `t` on some cameras only has no
      // lead in the frame that switches clocks: the velocity is unsteady there.)
      req.camera_ms = camera_t_ms > 0.0 ? camera_t_ms : double(job.header.recv_us) / 1000.0;
    } else {
      metrics_.nonfinite_camera();
      req.camera = vit->second.last_good;
    }
    req.mode = set.mode == protocol::Mode::true_geometry ? engine::Mode::True : engine::Mode::Impostor;
    // Planned for the rate all moving sessions want together (one session: its own), so that
    // N viewers at 30 frames/s each get frames planned for 30 N a second rather than sharing
    // out 30. The still frame gets a larger frame budget, so the planner refreshes more
    // impostors.
    const double demand_fps = moving_fps + (best_moving ? 0.0 : set.target_fps);
    const double plan_fps = planned_fps(set.target_fps, demand_fps, refined);
    req.target_fps = float(refined ? plan_fps : plan_fps / kMovingBudgetFraction);
    req.now_ms = double(t0) / 1000.0;
    // The still frame is off the schedule, so it owes nothing: without the last frame's time
    // the planner carries only unspent time into it, not the moving frames' debt.
    req.last_frame_ms = refined ? 0.0f : vit->second.last_frame_ms;
    // Late latching: a camera that arrived while the frame was planned and baked is the one it
    // is drawn from (and echoes), so its latency counts the drawing only. A moving frame first
    // waits a little for a camera that is due (wait_for_due_camera): measured on the default
    // forest at 800x600 with 60 cameras a second, latency p50 / p95 fell by about 5 / 4 ms at
    // the same frame rate (docs/results.md, eighteenth run).
    req.refresh_camera = [&](scene::Camera& cam) {
      if (!refined) wait_for_due_camera(*best, other_due, seen);
      std::lock_guard lock(best->mu);
      if (best->camera_seq == job.header.camera_seq) return false;
      const scene::Camera newer = to_camera(best->pose);
      if (!finite_camera(newer, aspect)) return false;
      cam = newer;
      vit->second.last_good = newer;
      job.header.camera_seq = best->camera_seq;
      job.header.recv_us = best->camera_recv_us;
      return true;
    };
    const engine::FrameStats st = eng->render(vit->second.view, req, fit->second);
    if (st.camera_refreshed) metrics_.camera_latched();
    const std::int64_t tr = now_us();
    gl::Readback::read_gl_order(fit->second, job.image);  // bottom row first: see encode_main
    const std::int64_t t1 = now_us();
    job.render_ms = ms_between(t0, t1);
    ServerMetrics::RenderParts parts;
    parts.plan_s = st.plan_ms / 1000.0;
    if (st.timed) {
      parts.bake_s = st.bake_ms / 1000.0;
      parts.draw_s = st.draw_ms / 1000.0;
    }
    parts.readback_s = ms_between(tr, t1) / 1000.0;
    parts.thread = index;
    parts.floor_bound = st.floor_bound;
    parts.leading = st.leading;
    if (req.mode == engine::Mode::Impostor) {
      parts.scene_quality = st.scene_quality;
      parts.impostors = st.impostors;
      parts.failures = st.failures;
      parts.pops = st.pops;
    }
    metrics_.render_parts(parts);
    vit->second.last_frame_ms = float(job.render_ms);
    prev_end = t1;
    prev_id = best->id;
    const impostor::MetricsReport m = vit->second.view.metrics();
    {
      std::lock_guard lock(best->mu);
      best->impostors_displayed = st.impostors;
      best->scene_quality = st.scene_quality;
      best->failure_rate = m.failure_rate;
      best->window.impostors_rendered += st.bakes;
    }
    job.header.width = std::uint16_t(job.image.width);
    job.header.height = std::uint16_t(job.image.height);
    job.header.render_us = clamp_u32(job.render_ms * 1000.0);
    job.header.flags = std::uint8_t((refined ? protocol::kFlagRefined : 0) |
                                    (req.mode == engine::Mode::True ? protocol::kFlagTrueGeometry : 0));
    job.session = std::move(best);
    push_job(std::move(job));
  }
  views.clear();
  fbs.clear();
  eng.reset();  // GL objects go before the context
}

void RenderLoop::wait_for_due_camera(Session& s, std::int64_t other_due, std::uint64_t& seen) {
  std::int64_t until = 0;
  std::uint32_t seq = 0;
  {
    std::lock_guard lock(s.mu);
    until = std::min(s.pacer.latch_wait_until(now_us()), other_due);
    seq = s.camera_seq;
  }
  const std::int64_t t0 = now_us();
  if (until <= t0) return;
  while (!stop_ && now_us() < until) {
    hub_.wait_render(until, seen);  // woken by any event: only the new camera ends the wait
    std::lock_guard lock(s.mu);
    if (s.camera_seq != seq || s.closed) break;
  }
  metrics_.latch_waited(double(now_us() - t0) / 1e6);
}

void RenderLoop::push_job(Job job) {
  {
    std::lock_guard lock(job_mu_);
    jobs_.push_back(std::move(job));
  }
  job_cv_.notify_one();
}

// ---- encoder threads ----
void RenderLoop::encode_main() {
  codec::JpegEncoder enc;
  std::vector<std::uint8_t> jpg;
  for (;;) {
    Job job;
    {
      std::unique_lock lock(job_mu_);
      job_cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
      if (stop_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    const std::int64_t t0 = now_us();
    const bool ok = job.image.width > 0 && enc.encode(job.image.pixels.data(), job.image.width,
                                                      job.image.height, job.quality,
                                                      /*bottom_up=*/true, jpg);
    if (!ok) {
      {
        std::lock_guard lock(job.session->mu);
        job.session->pacer.on_discarded();
      }
      hub_.notify_render();  // its flow-control slot is free again
      continue;
    }
    EncodedFrame f;
    f.encode_ms = ms_between(t0, now_us());
    f.render_ms = job.render_ms;
    f.render_no = job.render_no;
    f.header = job.header;
    f.header.encode_us = clamp_u32(f.encode_ms * 1000.0);
    f.bytes.resize(kWirePad + protocol::kFrameHeaderSize + jpg.size());
    std::memcpy(f.bytes.data() + kWirePad + protocol::kFrameHeaderSize, jpg.data(), jpg.size());
    deliver(job, std::move(f));
  }
}

void RenderLoop::deliver(Job& job, EncodedFrame frame) {
  Session& s = *job.session;
  bool post = false;
  int dropped = 0;
  {
    std::lock_guard lock(s.mu);
    if (s.closed) return;
    const bool stale = frame.render_no <= s.last_sent_render_no ||
                       (s.outbox && s.outbox->render_no > frame.render_no);
    if (stale) {
      s.pacer.on_discarded();
      ++dropped;
    } else {
      if (s.outbox) {  // newest frame only: the unsent older one goes
        s.pacer.on_discarded();
        ++dropped;
      }
      s.outbox = std::move(frame);
      post = true;
    }
    s.frames_dropped += std::uint64_t(dropped);
  }
  for (int i = 0; i < dropped; ++i) metrics_.frame_dropped();
  if (post) hub_.post_writable(s.id);
  else hub_.notify_render();  // a slot freed up
}

}  // namespace canopy::stream
