// Oracle prefetcher (MODEL.md §5): Need(w) from the trace's own sub-cube stream, the rows' first
// touches concatenated in row order with repeats dropped. Exact by construction; the upper bound
// of what any prefetcher can achieve.
#include <vector>

#include "models.h"
#include "status.h"

namespace volmem::replay {

namespace {
class OraclePrefetcher final : public IPrefetcher {
 public:
  explicit OraclePrefetcher(const GridInfo& grid) : stamp_(grid.subcube_count(), 0) {}
  void need(const FrameTrace& f, const WorkUnit& u, std::vector<uint64_t>* out) override {
    if (!f.has_subcubes)
      throw Error("", "frame " + std::to_string(f.info.frame()), "oracle prefetch needs the sub-cube stream");
    ++epoch_;
    for (uint32_t r = u.row_begin; r < u.row_end; ++r) {
      const RowRecord& row = f.rows[r];
      for (uint32_t t = row.touch_begin; t < row.touch_begin + row.touch_count; ++t) {
        const uint64_t id = f.touches[t].id;
        if (stamp_[id] == epoch_) continue;
        stamp_[id] = epoch_;
        out->push_back(id);
      }
    }
  }

 private:
  std::vector<uint32_t> stamp_;  // last Need list that holds the sub-cube (per call epoch)
  uint32_t epoch_ = 0;
};
}  // namespace

std::unique_ptr<IPrefetcher> make_prefetch_oracle(const GridInfo& grid) {
  return std::make_unique<OraclePrefetcher>(grid);
}

}  // namespace volmem::replay
