// impostor/device.hpp — the small, GL-free interface through which the policy reaches the GPU.
//
// The planner and cache decide; a Device does. Three calls:
//   allocate(spec)  reserve a texture slot of one size class (an atlas cell or an array layer);
//                   kNoSlot when the device is out of room (the cache then treats it as full),
//   release(slot)   give a slot back (called on eviction),
//   bake(req, slot) render the impostor described by req into the slot: a camera at
//                   req.eye_world aimed at req.target_world, frustum fitted to the bounding
//                   cylinder (radius, height), model `model` at LOD `lod`, fixed light from above.
// One optional query: has_room(spec) says whether allocate(spec) would succeed now; when it is
// false the cache replaces an entry of the same class first, whose slot fits for certain
// (default: always true).
// The GL implementation belongs to the engine; RecordingDevice (recording_device.hpp) is the fake
// used by the tests. Calls arrive in the order they must be executed, all from the planner's
// thread. Does NOT: report timings (feed them to CostModel::observe_* instead).
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>

namespace canopy::impostor {

using SlotHandle = std::uint32_t;
inline constexpr SlotHandle kNoSlot = 0;

using EntryId = std::uint32_t;
inline constexpr EntryId kNoEntry = 0xFFFFFFFFu;

struct SlotSpec {
  int size_class = 0;       // index into the cache's size classes (0 = smallest)
  int texels = 0;           // square texture edge
  std::uint64_t bytes = 0;  // what the cache charges for it (incl. mipmaps)
};

struct BakeRequest {
  EntryId entry = kNoEntry;  // the cache entry being filled
  std::uint32_t object = 0;  // the object it was planned for
  std::uint32_t model = 0;
  int lod = 0;
  int size_class = 0;
  int texels = 0;
  glm::vec3 eye_world{0.0f};              // where it is rendered from: the viewer, or with
                                          // GREMM a little ahead of it (Config::lead_max_ms)
  glm::vec3 target_world{0.0f};           // cylinder centre of the object
  glm::vec3 dir_model{0.0f, 0.0f, 1.0f};  // object->viewer, in model space (what is cached)
  float distance = 0.0f;                  // |eye - target|
  float radius = 0.0f;                    // bounding cylinder
  float height = 0.0f;
  float yaw_deg = 0.0f;  // the instance's yaw (world<->model)
};

class Device {
 public:
  virtual ~Device();
  virtual SlotHandle allocate(const SlotSpec& spec) = 0;
  virtual void release(SlotHandle slot) = 0;
  virtual void bake(const BakeRequest& request, SlotHandle slot) = 0;
  [[nodiscard]] virtual bool has_room(const SlotSpec& /*spec*/) const { return true; }
};

}  // namespace canopy::impostor
