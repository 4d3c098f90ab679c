// The allocator setting of common/machine.h: before it glibc serves a 64 MB block with its own
// mmap (and unmaps it on free: the next training step faults it in again); after it the block
// comes from the heap and its pages stay mapped for the next step, in a thread of its own too.
#include <gtest/gtest.h>
#include <malloc.h>
#include <sys/resource.h>

#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

#include "common/machine.h"

namespace mtp {
namespace {

void* volatile g_block = nullptr;  // keeps the compiler from eliding the malloc/free pair

// Minor page faults of the calling thread so far.
long ThreadPageFaults() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  return u.ru_minflt;
}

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

// A worker thread's training step in miniature: 150 MB in 1 MB blocks, freed at the end of each
// step. On a thread arena's 64 MB heaps glibc unmaps the heaps the step emptied (22274 of its
// 38400 pages faulted in again every step, measured); on the main heap they stay mapped.
TEST(MachineTest, AThreadsFreedBlocksStayMappedForItsNextStep) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the sanitizer's allocator replaces glibc's";
#endif
  ASSERT_TRUE(KeepLargeAllocationsInHeap());
  constexpr int kBlocks = 150;
  constexpr size_t kBlock = 1u << 20;
  std::vector<long> faults;
  std::thread worker([&] {
    for (int step = 0; step < 4; ++step) {
      const long before = ThreadPageFaults();
      std::vector<void*> blocks;
      for (int i = 0; i < kBlocks; ++i) {
        blocks.push_back(std::malloc(kBlock));
        std::memset(blocks.back(), 1, kBlock);
      }
      for (auto b = blocks.rbegin(); b != blocks.rend(); ++b) std::free(*b);
      faults.push_back(ThreadPageFaults() - before);
    }
  });
  worker.join();
  const long pages = static_cast<long>(kBlocks * kBlock / 4096);
  EXPECT_GT(faults[0], pages / 2);  // the first step maps its pages
  for (size_t step = 1; step < faults.size(); ++step)
    EXPECT_LT(faults[step], pages / 100) << "step " << step;
}

}  // namespace
}  // namespace mtp
