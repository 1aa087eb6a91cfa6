#include <gtest/gtest.h>

#include "impostor/recording_device.hpp"

namespace canopy::impostor {
namespace {

TEST(ImpostorRecordingDevice, RecordsInOrderAndTracksSlots) {
  RecordingDevice dev;
  const SlotHandle a = dev.allocate({0, 32, 5462});
  const SlotHandle b = dev.allocate({1, 64, 21846});
  ASSERT_NE(a, kNoSlot);
  ASSERT_NE(b, kNoSlot);
  EXPECT_NE(a, b);
  BakeRequest r;
  r.object = 9;
  dev.bake(r, a);
  dev.release(a);
  dev.release(a);  // double free: recorded as bad
  dev.bake(r, a);  // bake into a released slot: bad
  ASSERT_EQ(dev.calls.size(), 6u);
  EXPECT_EQ(dev.calls[0].op, RecordingDevice::Op::allocate);
  EXPECT_EQ(dev.calls[2].op, RecordingDevice::Op::bake);
  EXPECT_EQ(dev.calls[2].request.object, 9u);
  EXPECT_EQ(dev.count(RecordingDevice::Op::release), 2u);
  EXPECT_EQ(dev.bakes().size(), 2u);
  EXPECT_EQ(dev.bad_releases, 1u);
  EXPECT_EQ(dev.bad_bakes, 1u);
  EXPECT_EQ(dev.live.size(), 1u);
}

TEST(ImpostorRecordingDevice, SlotLimit) {
  RecordingDevice dev;
  dev.slot_limit = 2;
  EXPECT_NE(dev.allocate({}), kNoSlot);
  const SlotHandle s = dev.allocate({});
  EXPECT_NE(s, kNoSlot);
  EXPECT_EQ(dev.allocate({}), kNoSlot);
  dev.release(s);
  EXPECT_NE(dev.allocate({}), kNoSlot);
}

}  // namespace
}  // namespace canopy::impostor
