#include "engine.hpp"

#include <epoxy/gl.h>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <chrono>
#include <numeric>
#include <unordered_map>


namespace canopy::engine {
namespace {

enum TimerKind : uint32_t { kBake = 0, kTrue = 1, kQuads = 2 };

double now_ms() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

impostor::Camera policy_camera(const scene::Camera& c, int w, int h) {
  impostor::Camera p;
  p.position = c.pos;
  p.forward = c.forward();
  p.up = c.up();
  p.vfov_deg = c.fov;
  p.aspect = float(w) / float(std::max(1, h));
  p.near_m = kNearPlane;
  p.width_px = w;
  p.height_px = h;
  return p;
}

}  // namespace

const char* mode_name(Mode m) { return m == Mode::True ? "true" : "impostor"; }

// The impostor policy's Device, on the shared texture atlas: it owns the slots the shared
// cache allocated and their baked quads, under handles of its own. Bake times go to the timer
// of the view being planned.
class GlImpostorDevice final : public impostor::Device {
 public:
  explicit GlImpostorDevice(Engine& engine) : engine_(engine) {}
  ~GlImpostorDevice() override {
    for (const auto& [h, e] : entries_) engine_.atlas_.free(e.slot);
  }

  impostor::SlotHandle allocate(const impostor::SlotSpec& spec) override {
    const gl::Slot s = engine_.atlas_.allocate(spec.size_class);
    if (!s.valid()) return impostor::kNoSlot;
    while (next_ == impostor::kNoSlot || entries_.count(next_)) ++next_;  // after wrap-around
    const impostor::SlotHandle h = next_++;
    entries_[h] = {s, gl::BakedQuad{}};
    return h;
  }
  bool has_room(const impostor::SlotSpec& spec) const override {
    return engine_.atlas_.has_room(spec.size_class);
  }
  void release(impostor::SlotHandle h) override {
    auto it = entries_.find(h);
    if (it == entries_.end()) return;
    engine_.atlas_.free(it->second.slot);
    entries_.erase(it);
  }
  void bake(const impostor::BakeRequest& r, impostor::SlotHandle h) override {
    auto it = entries_.find(h);
    if (it == entries_.end()) return;
    const GpuForest& gpu = *engine_.gpu_;
    gl::BakeInput in;
    in.eye = r.eye_world;
    const bool cluster = r.model >= gpu.model_count();
    const size_t c = cluster ? r.model - gpu.model_count() : 0;
    if (cluster && c >= engine_.clusters_.size()) return;
    int lod = 0;
    std::vector<std::vector<gl::InstanceGPU>> storage;
    std::vector<gl::TreeBatch> batches;
    if (cluster) {  // all its trees at their coarsest LOD, in one impostor
      const Engine::ClusterObject& cl = engine_.clusters_[c];
      batches = gpu.coarsest_batches(cl.members, storage);
      in.instance = cl.pseudo;
      in.radius = cl.radius;
      in.height = cl.height;
    } else {
      const treegen::Bounds& b = engine_.forest_.models()[r.model].tree.bounds;
      lod = std::clamp(r.lod, 0, gpu.lod_count(r.model) - 1);
      in.instance = gpu.instance(r.object);
      in.radius = b.radius;
      in.height = b.height;
      in.hull = engine_.forest_.models()[r.model].hull;
    }
    const double t0 = now_ms();
    if (timer) timer->begin({kBake, r.model, uint32_t(lod), 1});
    it->second.quad = cluster ? engine_.atlas_.bake(engine_.renderer_, batches, in, it->second.slot)
                              : engine_.atlas_.bake(engine_.renderer_, gpu.mesh(r.model, lod), in,
                                                    it->second.slot);
    if (timer) timer->end();
    bake_cpu_ms += now_ms() - t0;
    ++bakes;
  }
  struct Entry {
    gl::Slot slot;
    gl::BakedQuad quad;
  };
  const Entry* entry(impostor::SlotHandle h) const {
    auto it = entries_.find(h);
    return it == entries_.end() ? nullptr : &it->second;
  }

  Engine& engine_;
  gl::GpuTimer* timer = nullptr;  // the planned view's (set by Engine::render)
  double bake_cpu_ms = 0;
  uint32_t bakes = 0;

 private:
  std::unordered_map<impostor::SlotHandle, Entry> entries_;
  impostor::SlotHandle next_ = 1;  // 0 is kNoSlot
};

View::View(View&&) noexcept = default;
View& View::operator=(View&&) noexcept = default;
View::~View() = default;

Engine::Engine(const Forest& forest) : forest_(forest) {}
Engine::~Engine() = default;

bool Engine::init(const impostor::Config& cfg, std::string& error) {
  cfg_ = cfg.resolved();
  gpu_ = std::make_unique<GpuForest>(forest_);
  if (!renderer_.init(error)) return false;
  const auto& terrain_spec = forest_.layout().spec.terrain;
  if (terrain_spec && terrain_spec->shadows && gpu_->terrain()) {
    // Every tree at its coarsest LOD, once: the light is fixed and the scene static.
    std::vector<uint32_t> all(forest_.instances().size());
    std::iota(all.begin(), all.end(), 0u);
    std::vector<std::vector<gl::InstanceGPU>> storage;
    const std::vector<gl::TreeBatch> batches = gpu_->coarsest_batches(all, storage);
    if (!renderer_.render_ground_shadow(*gpu_->terrain(), terrain_spec->size, batches,
                                        kGroundShadowTexels, error))
      return false;
  }
  cache_ = std::make_unique<impostor::Cache>(cfg_);
  // The atlas's layers are squares of the largest size class; a budget too small for two of
  // them (plus the bake depth buffer) lowers the largest class until they fit, so a small
  // cache_mb still caches impostors, at lower resolution.
  const auto two_layers = [](int texels) { return gl::ImpostorAtlas::layers_bytes(texels, 2); };
  const size_t budget = size_t(cache_->budget_bytes());
  if (budget > 0 && two_layers(cfg_.max_texels) > budget) {
    while (cfg_.max_texels > cfg_.min_texels && two_layers(cfg_.max_texels) > budget)
      cfg_.max_texels /= 2;
    cache_ = std::make_unique<impostor::Cache>(cfg_);
  }
  const impostor::Cache& sizing = *cache_;
  if (cfg_.cluster_factor > 0) init_clusters();
  GLint max_layers = 256;
  glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
  // One array of the largest class's squares shared by every class, never more than the
  // cache's budget. It is created at that size: growing it later copies the whole array, which
  // stalled a streamed frame by 120-240 ms on llvmpipe, seconds into a session.
  gl::AtlasConfig atlas_cfg;
  for (int c = 0; c < sizing.class_count(); ++c) atlas_cfg.sizes.push_back(sizing.texels_of(c));
  atlas_cfg.max_layers = max_layers;
  atlas_cfg.max_bytes = size_t(sizing.budget_bytes());
  atlas_cfg.initial_layers = atlas_cfg.max_bytes > 0 ? gl::AtlasConfig::kFillCap : 0;
  if (!atlas_.init(atlas_cfg, error)) return false;
  const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
  const bool software = renderer && std::string(renderer).find("llvmpipe") != std::string::npos;
  use_queries_ = !software && epoxy_has_gl_extension("GL_ARB_timer_query");
  device_ = std::make_unique<GlImpostorDevice>(*this);
  return true;
}

View Engine::make_view() {
  View v;
  v.planner_ = std::make_unique<impostor::Planner>(cfg_, *cache_);
  for (uint32_t m = 0; m < forest_.models().size(); ++m)
    v.planner_->set_lod_quality(m, forest_.models()[m].lod_quality);
  for (size_t c = 0; c < clusters_.size(); ++c)  // one "LOD": the trees' coarsest
    v.planner_->set_lod_quality(uint32_t(forest_.models().size() + c), {1.0f});
  v.cluster_far_.assign(clusters_.size(), 0);
  v.metrics_ = std::make_unique<impostor::Metrics>(cfg_);
  v.timer_ = std::make_unique<gl::GpuTimer>(use_queries_);
  return v;
}

void Engine::collect_timings(View& view) {
  impostor::CostModel& cost = view.planner_->cost();
  view.timer_->collect([&](const gl::TimerTag& t, double ms) {
    switch (t.kind) {
      case kBake: cost.observe_bake(t.model, int(t.lod), float(ms)); break;
      case kTrue: cost.observe_true(t.model, int(t.lod), float(ms / std::max(1u, t.count))); break;
      case kQuads: cost.observe_quads(t.count, float(ms)); break;
      default: break;
    }
  });
}

void Engine::init_clusters() {
  const scene::Clustering& k = forest_.layout().clusters;
  const auto& cyl = forest_.cylinders();
  clusters_.clear();
  for (const scene::Cluster& c : k.clusters) {
    ClusterObject o;
    o.members = c.members;
    o.sphere = c.sphere;
    const glm::vec3 mid = c.box.centre();
    float r = 0;
    for (uint32_t i : c.members)
      r = std::max(r, glm::length(glm::vec2(cyl[i].centre.x - mid.x, cyl[i].centre.z - mid.z)) + cyl[i].radius);
    o.radius = std::max(r, 1e-3f);
    o.height = std::max(c.box.max.y - c.box.min.y, 1e-3f);
    o.centre = glm::vec3(mid.x, c.box.min.y + 0.5f * o.height, mid.z);
    o.pseudo = {mid.x, c.box.min.y, mid.z, 1.0f, 1.0f, 0.0f, 1.0f, 1.0f};
    clusters_.push_back(std::move(o));
  }
  cluster_seen_.assign(clusters_.size(), 0);
}

// The policy's objects for this frame: visible trees, except those of far clusters, which are
// replaced by one object per cluster (hysteresis: far beyond f*r, near again below 0.8*f*r).
void Engine::gather_objects(View& view, const glm::vec3& eye, FrameStats& s) {
  objects_.clear();
  const bool clustering = !clusters_.empty();
  const uint32_t n_inst = uint32_t(forest_.instances().size());
  const uint32_t n_models = uint32_t(forest_.models().size());
  if (clustering) {
    view.cluster_far_.resize(clusters_.size(), 0);
    const float f = cfg_.cluster_factor;
    for (size_t c = 0; c < clusters_.size(); ++c) {
      const float d = glm::length(eye - clusters_[c].sphere.centre);
      const float limit = (view.cluster_far_[c] ? 0.8f : 1.0f) * f * clusters_[c].sphere.radius;
      view.cluster_far_[c] = d > limit ? 1 : 0;
    }
    std::fill(cluster_seen_.begin(), cluster_seen_.end(), 0);
  }
  const std::vector<uint32_t>& assignment = forest_.layout().clusters.assignment;
  for (uint32_t i : visible_) {
    if (clustering && i < assignment.size() && view.cluster_far_[assignment[i]]) {
      cluster_seen_[assignment[i]] = 1;
      continue;
    }
    const scene::Cylinder& c = forest_.cylinders()[i];
    const scene::Instance& inst = forest_.instances()[i];
    objects_.push_back({i, inst.model, gpu_->lod_count(inst.model), c.centre, c.radius, c.height,
                        inst.yaw_deg});
  }
  for (size_t c = 0; clustering && c < clusters_.size(); ++c) {
    if (!cluster_seen_[c]) continue;
    const ClusterObject& cl = clusters_[c];
    objects_.push_back({n_inst + uint32_t(c), n_models + uint32_t(c), 1, cl.centre, cl.radius,
                        cl.height, 0.0f});
    ++s.clusters;
  }
}

void Engine::draw_true(const std::vector<uint32_t>& visible, FrameStats& s) {
  const size_t models = gpu_->model_count();
  batch_storage_.assign(models, {});
  for (uint32_t i : visible) batch_storage_[forest_.instances()[i].model].push_back(gpu_->instance(i));
  std::vector<gl::TreeBatch> batches;
  for (uint32_t m = 0; m < models; ++m)
    if (!batch_storage_[m].empty()) batches.push_back({&gpu_->mesh(m, 0), batch_storage_[m]});
  renderer_.draw_trees(batches);
  s.true_draws = uint32_t(visible.size());
}

void Engine::draw_planned(View& view, const std::vector<uint32_t>& visible, const glm::mat4& vp,
                          const glm::vec3& eye, FrameStats& s) {
  const impostor::FramePlan& plan = view.planner_->last_plan();
  const impostor::Cache& cache = view.planner_->cache();
  const int max_lods = treegen::kMaxLods;
  batch_storage_.assign(gpu_->model_count() * size_t(max_lods), {});
  quads_.clear();
  const uint32_t n_inst = uint32_t(forest_.instances().size());
  auto add = [&](uint32_t object, const impostor::Representation& rep, float alpha) {
    const bool cluster = object >= n_inst;  // a far cluster: its trees, or one quad for all
    if (cluster && object - n_inst >= clusters_.size()) return;
    const ClusterObject* cl = cluster ? &clusters_[object - n_inst] : nullptr;
    if (rep.kind == impostor::Kind::true_geometry) {
      const auto push = [&](uint32_t i, int lod) {
        gl::InstanceGPU inst = gpu_->instance(i);
        inst.alpha = alpha;
        const uint32_t model = forest_.instances()[i].model;
        lod = lod < 0 ? gpu_->lod_count(model) - 1 : std::clamp(lod, 0, gpu_->lod_count(model) - 1);
        batch_storage_[model * size_t(max_lods) + size_t(lod)].push_back(inst);
      };
      if (cl) {
        for (uint32_t i : cl->members) push(i, -1);  // coarsest
      } else {
        push(object, std::max(rep.lod, 0));
      }
    } else if (rep.kind == impostor::Kind::impostor) {
      const impostor::CacheEntry* e = cache.get(rep.entry);
      const GlImpostorDevice::Entry* d = e ? device_->entry(e->slot) : nullptr;
      if (!d) return;
      gl::InstanceGPU inst = cl ? cl->pseudo : gpu_->instance(object);
      inst.alpha = alpha;
      const float height =
          cl ? cl->height : forest_.models()[forest_.instances()[object].model].tree.bounds.height;
      quads_.push_back(gl::place_quad(d->quad, inst, height, d->slot));
    }
  };
  for (const impostor::DrawItem& d : plan.draws) {
    const bool fading = d.previous.kind != impostor::Kind::none;
    add(d.object, d.current, fading ? d.blend : 1.0f);
    // The outgoing side's alpha is negative: it takes the pixels the incoming one leaves
    // (kScreenDoorGlsl), so the two together cover what either alone would.
    if (fading) add(d.object, d.previous, -(1.0f - d.blend));
  }
  (void)visible;
  gl::GpuTimer& timer = *view.timer_;
  for (uint32_t m = 0; m < gpu_->model_count(); ++m) {
    for (int lod = 0; lod < gpu_->lod_count(m); ++lod) {
      const auto& inst = batch_storage_[m * size_t(max_lods) + size_t(lod)];
      if (inst.empty()) continue;
      const gl::TreeBatch batch{&gpu_->mesh(m, lod), inst};
      const double t0 = now_ms();
      timer.begin({kTrue, m, uint32_t(lod), uint32_t(inst.size())});
      renderer_.draw_trees(std::span<const gl::TreeBatch>(&batch, 1));
      timer.end();
      s.true_ms += now_ms() - t0;
      s.triangles += gpu_->mesh(m, lod).triangles() * inst.size();
      s.true_draws += uint32_t(inst.size());
    }
  }
  if (!quads_.empty()) {
    const double t0 = now_ms();
    timer.begin({kQuads, 0, 0, uint32_t(quads_.size())});
    atlas_.draw(quads_, vp, eye);
    timer.end();
    s.quads_ms = now_ms() - t0;
    s.triangles += quads_.size() * 2;
  }
  s.impostors = plan.impostors;
}

FrameStats Engine::render(View& view, const FrameRequest& req, const gl::Framebuffer& fb) {
  FrameStats s;
  const double t0 = now_ms();
  collect_timings(view);
  // The last frame ended in glFinish, so reading earlier bakes' shapes waits on nothing.
  atlas_.refine();
  // Timing on a software rasteriser finishes the pipeline around every timed part, which
  // stops llvmpipe overlapping one part's vertex work with another's rasterisation (a tenth
  // of the frame): after a warm-up, only one frame in kTimedEvery is timed.
  s.timed = use_queries_ || view.frames_ < kTimedWarmup || view.frames_ % kTimedEvery == 0;
  ++view.frames_;
  view.timer_->set_sampling(s.timed);
  const float aspect = float(fb.width()) / float(std::max(1, fb.height()));
  // One frustum for the frame: trees here, terrain tiles below.
  const scene::Frustum frustum =
      scene::Frustum::from_camera(req.camera, aspect, kNearPlane, kFarPlane);
  forest_.visible(frustum, visible_);
  s.visible = uint32_t(visible_.size());
  scene::Camera camera = req.camera;

  if (req.mode == Mode::Impostor) {
    gather_objects(view, req.camera.pos, s);
    impostor::FrameInput in;
    in.camera = policy_camera(req.camera, fb.width(), fb.height());
    in.now_ms = req.now_ms;
    in.budget_ms = 1000.0f / std::max(0.1f, req.target_fps);
    in.objects = objects_;
    in.last_frame_ms = req.last_frame_ms;
    in.camera_ms = req.camera_ms;
    device_->bake_cpu_ms = 0;
    device_->bakes = 0;
    device_->timer = view.timer_.get();
    const double tp = now_ms();
    const impostor::FramePlan& plan = view.planner_->plan(in, *device_);
    const double plan_total = now_ms() - tp;
    view.has_plan_ = true;
    const impostor::FrameMetrics counted = view.metrics_->observe(plan);
    s.failures = counted.failures;
    s.pops = counted.pops;
    s.bake_ms = device_->bake_cpu_ms;
    s.plan_ms = std::max(0.0, plan_total - s.bake_ms);
    s.bakes = uint32_t(plan.bakes.size());
    s.critical = plan.critical;
    s.floor_bound = plan.floor_bound;
    s.leading = plan.leading;
    s.scene_quality = plan.scene_quality;
  }

  if (req.refresh_camera) s.camera_refreshed = req.refresh_camera(camera);
  const glm::mat4 view_m = camera.view();
  const glm::mat4 proj = camera.projection(aspect, kNearPlane, kFarPlane);
  const double td = now_ms();
  renderer_.begin(fb, view_m, proj);
  if (req.mode == Mode::True) {
    draw_true(visible_, s);
  } else {
    draw_planned(view, visible_, proj * view_m, camera.pos, s);
  }
  // The ground goes last: where trees already cover it, the depth test rejects its fragments
  // before they are shaded (llvmpipe skips blocks it rejects whole). Drawn first, every
  // ground pixel was shaded and most were then covered. The picture is the same but for
  // equal-depth ties (1-2 pixels a frame where a trunk meets the ground).
  if (const gl::GpuTerrain* terrain = gpu_->terrain()) {
    gpu_->visible_tiles(s.camera_refreshed
                            ? scene::Frustum::from_camera(camera, aspect, kNearPlane, kFarPlane)
                            : frustum,
                        tiles_);
    renderer_.draw_terrain(*terrain, tiles_);
  }
  if (req.mode == Mode::True) s.triangles = renderer_.triangles_drawn();
  s.terrain_triangles = renderer_.terrain_triangles_drawn();
  glFinish();  // the frame is complete when render() returns (readback follows)
  s.draw_ms = now_ms() - td;
  s.total_ms = now_ms() - t0;
  return s;
}

}  // namespace canopy::engine
