// Sparse mapper: a compact open-addressing map (linear probing, power-of-two capacity, grown at 1/2
// load), so replay state stays proportional to the sub-cubes the camera touches (DESIGN §4, §6).
#pragma once
#include <cstdint>
#include <vector>

#include "models.h"

namespace volmem::replay {

class SparseMapper {
 public:
  explicit SparseMapper(uint64_t /*subcube_count*/) { rehash(1024); }
  MapperEntry* find(uint64_t id) {
    for (uint64_t i = slot_of(id);; i = (i + 1) & mask_) {
      if (keys_[i] == kEmpty) return nullptr;
      if (keys_[i] == id) return &values_[i];
    }
  }
  MapperEntry& get(uint64_t id) {
    if ((used_ + 1) * 2 > keys_.size()) rehash(keys_.size() * 2);
    uint64_t i = slot_of(id);
    for (; keys_[i] != kEmpty; i = (i + 1) & mask_)
      if (keys_[i] == id) return values_[i];
    keys_[i] = id;
    values_[i] = MapperEntry{};
    ++used_;
    return values_[i];
  }
  uint64_t memory_bytes() const { return keys_.size() * (sizeof(uint64_t) + sizeof(MapperEntry)); }
  uint64_t size() const { return used_; }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};
  uint64_t slot_of(uint64_t id) const { return (id * 0x9E3779B97F4A7C15ull) >> shift_; }
  void rehash(uint64_t capacity) {
    std::vector<uint64_t> old_keys = std::move(keys_);
    std::vector<MapperEntry> old_values = std::move(values_);
    keys_.assign(capacity, kEmpty);
    values_.assign(capacity, MapperEntry{});
    mask_ = capacity - 1;
    shift_ = 64;
    for (uint64_t c = capacity; c > 1; c >>= 1) --shift_;
    used_ = 0;
    for (size_t k = 0; k < old_keys.size(); ++k) {
      if (old_keys[k] == kEmpty) continue;
      uint64_t i = slot_of(old_keys[k]);
      while (keys_[i] != kEmpty) i = (i + 1) & mask_;
      keys_[i] = old_keys[k];
      values_[i] = old_values[k];
      ++used_;
    }
  }
  std::vector<uint64_t> keys_;
  std::vector<MapperEntry> values_;
  uint64_t mask_ = 0, used_ = 0;
  int shift_ = 54;
};
static_assert(Mapper<SparseMapper>);

}  // namespace volmem::replay
