// canopy::engine — one frame: camera in -> cull -> plan -> bake -> draw -> (caller reads back).
//
// PURPOSE
//   Ties the pure-CPU impostor policy (impostor/) to the thin GL layer (gl/) for one Forest.
//   Engine owns what every viewer shares: meshes, the renderer, the impostor texture atlas and
//   the impostor cache (an impostor baked for one viewer serves every other whose view of that
//   model is close enough); a View holds one viewer's planner, cost model, metrics and timers. Mode::True draws every visible tree as full geometry (LOD 0)
//   — the baseline the thesis compares against; Mode::Impostor runs the GREMM frame loop.
//   With impostors.cluster_factor set, a far k-means cluster of trees is one more object for
//   the policy (object id = instances + cluster, model id = models + cluster): one impostor of
//   all its trees at their coarsest LOD, or those trees drawn true while it has none.
// USAGE
//   auto ctx = gl::Context::create();  Engine engine(*forest);  engine.init(cfg, err);
//   View view = engine.make_view(cfg);
//   gl::Framebuffer fb(800, 600);
//   FrameStats s = engine.render(view, {camera, Mode::Impostor, 20.0f, now_ms}, fb);
//   gl::Readback::read_now(fb, image);
// DOES NOT
//   Read pixels back, encode, pace, or own a thread. Views are not shared between viewers.
// THREADING
//   Render thread only (the GL context's thread); Engine and its Views are used from it alone.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/forest.hpp"
#include "engine/gpu_forest.hpp"
#include "gl/impostor_atlas.hpp"
#include "gl/renderer.hpp"
#include "gl/timer.hpp"
#include "impostor/cache.hpp"
#include "impostor/config.hpp"
#include "impostor/metrics.hpp"
#include "impostor/planner.hpp"

namespace canopy::engine {

enum class Mode { True, Impostor };
const char* mode_name(Mode m);

// Without timer queries (llvmpipe) a View times its first kTimedWarmup frames, then one in
// kTimedEvery (see FrameStats::timed).
inline constexpr uint64_t kTimedWarmup = 16, kTimedEvery = 4;

struct FrameRequest {
  scene::Camera camera;
  Mode mode = Mode::Impostor;
  float target_fps = 20.0f;
  double now_ms = 0.0;
  float last_frame_ms = 0.0f;  // measured whole-frame time of the previous frame (0 = unknown)
  // Late latching: called once the frame is planned and its impostors baked, just before it is
  // drawn. It may replace `camera` with a newer one (return true); the frame is then drawn
  // from that camera with the plan made for the first (trees culled by the first camera's
  // frustum, impostors chosen for it: the camera moves little within one frame). The time
  // from the newest camera to the finished frame is then the drawing only.
  std::function<bool(scene::Camera&)> refresh_camera;
  // When `camera` was sampled, in milliseconds on any clock (absent: now_ms): the planner's lead
  // takes the camera's velocity between samples (impostor::FrameInput::camera_ms).
  std::optional<double> camera_ms = std::nullopt;
};

struct FrameStats {
  double plan_ms = 0, bake_ms = 0, draw_ms = 0, total_ms = 0;
  double true_ms = 0, quads_ms = 0;  // parts of draw_ms (exact on llvmpipe when `timed`)
  // The GL parts were timed: always with timer queries; on llvmpipe, where timing means
  // finishing the pipeline around each part, the first kTimedWarmup frames of a view and then
  // one in kTimedEvery. Otherwise bake_ms, true_ms and quads_ms are submission times only and
  // the rasterisation they cause lands in draw_ms.
  bool timed = true;
  bool camera_refreshed = false;  // FrameRequest::refresh_camera gave a newer camera
  uint32_t visible = 0, true_draws = 0, impostors = 0, bakes = 0, critical = 0;
  uint32_t clusters = 0;  // far clusters planned as one object (cluster impostors)
  bool floor_bound = false;  // impostored: FramePlan::floor_bound
  bool leading = false;      // impostored: FramePlan::leading
  // impostored: this frame's impostor failures and pops (GREMM.md §10, impostor::Metrics)
  uint32_t failures = 0, pops = 0;
  size_t triangles = 0;
  size_t terrain_triangles = 0;  // terrain triangles submitted (the tiles in view)
  float scene_quality = 1.0f;
};

class GlImpostorDevice;

class View {
 public:
  View(View&&) noexcept;
  View& operator=(View&&) noexcept;
  ~View();
  const impostor::Planner& planner() const { return *planner_; }
  impostor::MetricsReport metrics() const { return metrics_->report(); }
  const impostor::FramePlan* last_plan() const { return has_plan_ ? &planner_->last_plan() : nullptr; }

 private:
  friend class Engine;
  View() = default;
  std::unique_ptr<impostor::Planner> planner_;
  std::unique_ptr<impostor::Metrics> metrics_;
  std::unique_ptr<gl::GpuTimer> timer_;  // this view's GL timings, for its cost model
  std::vector<uint8_t> cluster_far_;     // per cluster: planned as one object (hysteresis)
  uint64_t frames_ = 0;                  // frames rendered (picks the timed ones)
  bool has_plan_ = false;
};

class Engine {
 public:
  explicit Engine(const Forest& forest);
  ~Engine();
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Needs a current GL context. `cfg` is the impostor configuration (from the scene's
  // "impostors" object or the config file); it sizes the texture arrays.
  bool init(const impostor::Config& cfg, std::string& error);
  View make_view();
  FrameStats render(View& view, const FrameRequest& req, const gl::Framebuffer& fb);

  const Forest& forest() const { return forest_; }
  const impostor::Config& config() const { return cfg_; }
  size_t atlas_bytes() const { return atlas_.bytes(); }
  const gl::ImpostorAtlas& atlas() const { return atlas_; }
  const impostor::Cache& cache() const { return *cache_; }
  bool timer_queries() const { return use_queries_; }

 private:
  friend class GlImpostorDevice;
  void collect_timings(View& view);
  void draw_true(const std::vector<uint32_t>& visible, FrameStats& s);
  void draw_planned(View& view, const std::vector<uint32_t>& visible, const glm::mat4& vp,
                    const glm::vec3& eye, FrameStats& s);
  void init_clusters();
  void gather_objects(View& view, const glm::vec3& eye, FrameStats& s);

  // A k-means cluster as one object: its bounding cylinder (placed by `pseudo`, yaw 0, scale 1)
  // and its trees, drawn at their coarsest LOD.
  struct ClusterObject {
    glm::vec3 centre{0.0f};  // cylinder centre (mid-height)
    float radius = 0, height = 0;
    scene::Sphere sphere;
    gl::InstanceGPU pseudo{};
    std::vector<uint32_t> members;
  };

  const Forest& forest_;
  impostor::Config cfg_;
  std::unique_ptr<GpuForest> gpu_;
  gl::ForestRenderer renderer_;
  gl::ImpostorAtlas atlas_;
  std::unique_ptr<impostor::Cache> cache_;        // shared by every View's planner
  std::unique_ptr<GlImpostorDevice> device_;      // after atlas_: it frees its slots there
  bool use_queries_ = false;
  std::vector<uint32_t> visible_;
  std::vector<uint32_t> tiles_;  // terrain tiles in view this frame
  std::vector<impostor::VisibleObject> objects_;
  std::vector<std::vector<gl::InstanceGPU>> batch_storage_;  // [model * lods + lod]
  std::vector<gl::QuadDraw> quads_;
  std::vector<ClusterObject> clusters_;  // empty unless cluster_factor > 0
  std::vector<uint8_t> cluster_seen_;    // per frame: a visible member of the far cluster
};

}  // namespace canopy::engine
