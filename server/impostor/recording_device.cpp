#include "impostor/recording_device.hpp"

#include <algorithm>

namespace canopy::impostor {

bool RecordingDevice::has_room(const SlotSpec& /*spec*/) const {
  return !report_room || slot_limit == 0 || live.size() < slot_limit;
}

SlotHandle RecordingDevice::allocate(const SlotSpec& spec) {
  if (slot_limit != 0 && live.size() >= slot_limit) return kNoSlot;
  const SlotHandle s = next_++;
  if (next_ == kNoSlot) next_ = 1;
  live.insert(s);
  ++allocations;
  if (keep_calls) calls.push_back({Op::allocate, s, spec, {}});
  return s;
}

void RecordingDevice::release(SlotHandle slot) {
  if (live.erase(slot) == 0) ++bad_releases;
  ++releases;
  if (keep_calls) calls.push_back({Op::release, slot, {}, {}});
}

void RecordingDevice::bake(const BakeRequest& request, SlotHandle slot) {
  if (live.count(slot) == 0) ++bad_bakes;
  ++bake_count;
  if (keep_calls) calls.push_back({Op::bake, slot, {}, request});
}

std::size_t RecordingDevice::count(Op op) const {
  return static_cast<std::size_t>(
      std::count_if(calls.begin(), calls.end(), [op](const Call& c) { return c.op == op; }));
}

std::vector<BakeRequest> RecordingDevice::bakes() const {
  std::vector<BakeRequest> out;
  for (const Call& c : calls) {
    if (c.op == Op::bake) out.push_back(c.request);
  }
  return out;
}

}  // namespace canopy::impostor
