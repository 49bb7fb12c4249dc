// LRU post-cache of a few entries (DESIGN §2.5): most recently used first; a hit refreshes.
#pragma once
#include <cstdint>
#include <vector>

#include "models.h"

namespace volmem::replay {

class LruPostCache {
 public:
  explicit LruPostCache(uint32_t entries = 1) : keys_(entries, kEmpty), values_(entries, 0) {}
  bool lookup(uint64_t key, uint16_t* out) {
    if (keys_[0] == key) {  // the common case: the voxel just used
      *out = values_[0];
      return true;
    }
    for (size_t i = 1; i < keys_.size(); ++i) {
      if (keys_[i] != key) continue;
      const uint16_t v = values_[i];
      for (size_t j = i; j > 0; --j) {
        keys_[j] = keys_[j - 1];
        values_[j] = values_[j - 1];
      }
      keys_[0] = key;
      values_[0] = v;
      *out = v;
      return true;
    }
    return false;
  }
  void insert(uint64_t key, uint16_t value) {  // evicts the least recently used
    for (size_t j = keys_.size() - 1; j > 0; --j) {
      keys_[j] = keys_[j - 1];
      values_[j] = values_[j - 1];
    }
    keys_[0] = key;
    values_[0] = value;
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};
  std::vector<uint64_t> keys_;
  std::vector<uint16_t> values_;
};
static_assert(PostCache<LruPostCache>);

}  // namespace volmem::replay
