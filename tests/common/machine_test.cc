// The allocator setting of common/machine.h: before it glibc serves a 64 MB block with its own
// mmap (and unmaps it on free: the next training step faults it in again); after it the block
// comes from the heap and its pages stay mapped for the next step.
#include <gtest/gtest.h>
#include <malloc.h>

#include <cstdlib>
#include <cstring>

#include "common/machine.h"

namespace mtp {
namespace {

void* volatile g_block = nullptr;  // keeps the compiler from eliding the malloc/free pair

// Whether a fresh `bytes`-sized block is served by an mmap of its own.
bool ServedByMmap(size_t bytes) {
  const size_t before = mallinfo2().hblks;
  g_block = std::malloc(bytes);
  std::memset(g_block, 1, bytes);
  const bool mmapped = mallinfo2().hblks > before;
  std::free(g_block);
  return mmapped;
}

TEST(MachineTest, LargeBlocksStayInTheHeapAfterTheSetting) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the sanitizer's allocator replaces glibc's";
#endif
  constexpr size_t kBlock = 64u << 20;  // larger than glibc's largest dynamic mmap threshold
  EXPECT_TRUE(ServedByMmap(kBlock));
  ASSERT_TRUE(KeepLargeAllocationsInHeap());
  EXPECT_FALSE(ServedByMmap(kBlock));
  // Freed at the heap's top, it is not trimmed off either: the heap keeps its pages for the next.
  EXPECT_GE(mallinfo2().arena, kBlock);
}

}  // namespace
}  // namespace mtp
