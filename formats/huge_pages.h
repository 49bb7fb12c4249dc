// An allocator for the few per-frame arrays of hundreds of megabytes (a 512^3 frame's decoded Need
// entries: ~260 MB): blocks of 4 MiB and more are 2 MiB-aligned and marked MADV_HUGEPAGE, so that
// where transparent huge pages are enabled only for madvised memory (the usual default, "madvise")
// the kernel faults them in 2 MiB at a time. At 4 KiB pages such an array costs ~65 k page faults
// per frame, about a third of the sub-cube level's CPU time at 512^3 on a VM. Smaller blocks, and
// kernels without THP, behave as with std::allocator. Used as well by the readers' and writers'
// reused chunk buffers (chunk_format.h Buffer).
#pragma once
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <new>

namespace volmem {

inline constexpr size_t kHugePageBytes = size_t(2) << 20;
inline constexpr size_t kHugePageThreshold = size_t(4) << 20;  // smaller blocks: plain malloc

// `bytes` of memory to release with std::free; from kHugePageThreshold on, 2 MiB-aligned and advised
// MADV_HUGEPAGE. Throws std::bad_alloc.
inline void* allocate_huge_if_large(size_t bytes) {
  void* p = nullptr;
  if (bytes < kHugePageThreshold) {
    p = std::malloc(bytes == 0 ? 1 : bytes);
  } else {
    if (bytes > size_t(-1) - kHugePageBytes) throw std::bad_alloc();  // the rounding would wrap
    const size_t rounded = (bytes + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
    p = std::aligned_alloc(kHugePageBytes, rounded);
    if (p != nullptr) (void)::madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without THP, 4 KiB pages
  }
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

template <class T>
struct HugePageAllocator {
  using value_type = T;

  HugePageAllocator() noexcept = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}

  T* allocate(size_t n) {
    if (n > size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(allocate_huge_if_large(n * sizeof(T)));
  }
  void deallocate(T* p, size_t) noexcept { std::free(p); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept { return true; }
};

}  // namespace volmem
