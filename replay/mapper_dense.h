// Dense mapper: one entry per sub-cube of the volume in a flat array (the hardware's table).
#pragma once
#include <vector>

#include "huge_pages.h"
#include "models.h"

namespace volmem::replay {

class DenseMapper {
 public:
  explicit DenseMapper(uint64_t subcube_count) : entries_(subcube_count), present_(subcube_count, 0) {}
  MapperEntry* find(uint64_t id) { return present_[id] ? &entries_[id] : nullptr; }
  MapperEntry& get(uint64_t id) {
    present_[id] = 1;
    return entries_[id];
  }
  uint64_t memory_bytes() const { return entries_.size() * (sizeof(MapperEntry) + 1); }

 private:
  // one entry per sub-cube of the grid, made per frame (67 MB at 512^3): huge pages where the kernel has them
  std::vector<MapperEntry, HugePageAllocator<MapperEntry>> entries_;
  std::vector<uint8_t, HugePageAllocator<uint8_t>> present_;
};
static_assert(Mapper<DenseMapper>);

}  // namespace volmem::replay
