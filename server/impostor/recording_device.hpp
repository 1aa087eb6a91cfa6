// impostor/recording_device.hpp — a Device that only records what it is asked to do.
//
// Used by the unit tests and benchmarks: every allocate/release/bake lands in `calls` (in
// order), live slots are tracked so tests can check that nothing leaks or is double-freed, and
// `slot_limit` makes allocate() fail once that many slots are live (0 = no limit).
// Does NOT: render. Thread-safety: none needed (single-threaded use).
#pragma once

#include <cstdint>
#include <unordered_set>
#include <vector>

#include "impostor/device.hpp"

namespace canopy::impostor {

class RecordingDevice final : public Device {
 public:
  enum class Op : std::uint8_t { allocate, release, bake };
  struct Call {
    Op op = Op::allocate;
    SlotHandle slot = kNoSlot;
    SlotSpec spec;
    BakeRequest request;
  };

  SlotHandle allocate(const SlotSpec& spec) override;
  void release(SlotHandle slot) override;
  void bake(const BakeRequest& request, SlotHandle slot) override;
  [[nodiscard]] bool has_room(const SlotSpec& spec) const override;

  [[nodiscard]] std::size_t count(Op op) const;
  [[nodiscard]] std::vector<BakeRequest> bakes() const;
  void clear_calls() { calls.clear(); }

  std::vector<Call> calls;
  std::unordered_set<SlotHandle> live;
  std::size_t slot_limit = 0;      // allocate() fails once this many slots are live (0 = never)
  bool report_room = false;        // has_room() tells the truth about slot_limit (else: true)
  bool keep_calls = true;          // false: count only (benchmarks)
  std::uint64_t bad_releases = 0;  // release of a slot that is not live
  std::uint64_t bad_bakes = 0;     // bake into a slot that is not live
  std::uint64_t allocations = 0, releases = 0, bake_count = 0;

 private:
  SlotHandle next_ = 1;
};

}  // namespace canopy::impostor
