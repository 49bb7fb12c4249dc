// HugePageAllocator (formats/huge_pages.h): blocks of kHugePageThreshold and more start on a 2 MiB
// boundary (what lets the kernel back them with transparent huge pages), smaller ones are plain
// allocations, and a vector on it behaves as any vector (grows, copies, keeps its values).
#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>
#include <vector>

#include "huge_pages.h"
#include "trace_model.h"

namespace volmem {
namespace {

TEST(HugePages, LargeBlocksAreHugePageAligned) {
  HugePageAllocator<uint64_t> a;
  const size_t large = kHugePageThreshold / sizeof(uint64_t) + 3;  // just past the threshold, not a page multiple
  uint64_t* p = a.allocate(large);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % kHugePageBytes, 0u);
  p[0] = 1;
  p[large - 1] = 2;  // the whole block is usable
  EXPECT_EQ(p[0] + p[large - 1], 3u);
  a.deallocate(p, large);
  uint64_t* q = a.allocate(16);
  ASSERT_NE(q, nullptr);
  q[15] = 7;
  EXPECT_EQ(q[15], 7u);
  a.deallocate(q, 16);
  EXPECT_THROW((void)a.allocate(size_t(-1) / 4), std::bad_array_new_length);
}

TEST(HugePages, FrameVectorsBehaveAsVectors) {
  FrameVector<uint32_t> v;
  for (uint32_t i = 0; i < 3'000'000; ++i) v.push_back(i);  // grows through the threshold
  EXPECT_EQ(reinterpret_cast<uintptr_t>(v.data()) % kHugePageBytes, 0u);
  EXPECT_EQ(std::accumulate(v.begin(), v.end(), uint64_t{0}), uint64_t{2'999'999} * 3'000'000 / 2);
  FrameVector<uint32_t> copy = v;
  EXPECT_EQ(copy, v);
  copy.resize(10);
  copy.shrink_to_fit();
  EXPECT_EQ(copy.back(), 9u);
}

}  // namespace
}  // namespace volmem
