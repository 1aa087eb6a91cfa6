// keep_large_allocations(): what it changes in glibc's allocator, seen through mallinfo2().
#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>
#include <cstring>

#include "app/cli.hpp"

namespace {

// Without it, glibc serves a block this size (above its 128 KiB starting mmap threshold) with
// its own mmap and unmaps it on free, so each frame that allocates and frees one pays the page
// faults again. With it the block comes from the heap and stays there once freed.
TEST(KeepLargeAllocations, AFreedLargeBlockStaysInTheHeapForTheNext) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "a sanitizer's allocator replaces glibc's";
#endif
  canopy::app::keep_large_allocations();
  constexpr std::size_t kBlock = 8u << 20;
  const struct mallinfo2 before = mallinfo2();
  void* p = std::malloc(kBlock);
  ASSERT_NE(p, nullptr);
  std::memset(p, 1, kBlock);  // touched, as a frame's buffers are
  const struct mallinfo2 held = mallinfo2();
  EXPECT_LT(held.hblkhd, before.hblkhd + kBlock) << "the block is not a mapping of its own";
  EXPECT_GE(held.uordblks, before.uordblks + kBlock) << "it is heap in use";
  std::free(p);
  const struct mallinfo2 after = mallinfo2();
  EXPECT_GE(after.fordblks, kBlock) << "freed, it stays in the heap (not trimmed)";
  EXPECT_GE(after.arena, held.arena);
  void* again = std::malloc(kBlock);
  ASSERT_NE(again, nullptr);
  EXPECT_EQ(mallinfo2().arena, after.arena) << "the next one reuses it: the heap did not grow";
  std::free(again);
}

}  // namespace
