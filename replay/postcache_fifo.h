// FIFO post-cache: entries replaced in insertion order; hits do not reorder.
#pragma once
#include <cstdint>
#include <vector>

#include "models.h"

namespace volmem::replay {

class FifoPostCache {
 public:
  explicit FifoPostCache(uint32_t entries = 1) : keys_(entries, kEmpty), values_(entries, 0) {}
  bool lookup(uint64_t key, uint16_t* out) {
    for (size_t i = 0; i < keys_.size(); ++i)
      if (keys_[i] == key) {
        *out = values_[i];
        return true;
      }
    return false;
  }
  void insert(uint64_t key, uint16_t value) {
    keys_[next_] = key;
    values_[next_] = value;
    if (++next_ == keys_.size()) next_ = 0;
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};
  std::vector<uint64_t> keys_;
  std::vector<uint16_t> values_;
  size_t next_ = 0;
};
static_assert(PostCache<FifoPostCache>);

}  // namespace volmem::replay
