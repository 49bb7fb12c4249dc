// Oracle prefetcher (MODEL.md §5): Need(w) from the trace's own sub-cube stream, the rows' first
// touches concatenated in row order with repeats dropped (or the frame's recorded Need list, which is
// the same list: the sub-cube level reads it instead of the stream). Exact by construction; the upper
// bound of what any prefetcher can achieve.
#include <vector>

#include "models.h"
#include "status.h"

namespace volmem::replay {

namespace {
class OraclePrefetcher final : public IPrefetcher {
 public:
  explicit OraclePrefetcher(const GridInfo&) {}
  void need(const FrameTrace& f, const WorkUnit& u, std::vector<uint64_t>* out) override {
    if (!f.has_subcubes && f.has_need) {  // the recorded Need list is this very list (FORMAT.md §5 "Need lists")
      const NeedUnit& n = f.need_units[u.need_unit];
      for (uint32_t k = 0; k < n.entry_count; ++k) out->push_back(f.need[n.entry_begin + k].id);
      return;
    }
    if (!f.has_subcubes)
      throw Error("", "frame " + std::to_string(f.info.frame()), "oracle prefetch needs the sub-cube stream");
    uint64_t touches = 0;
    for (uint32_t r = u.row_begin; r < u.row_end; ++r) touches += f.rows[r].touch_count;
    // Open-addressing set sized to this unit's touches (state proportional to the touched sub-cubes,
    // never to the volume).
    size_t cap = 16;
    while (cap < 2 * touches) cap *= 2;
    std::vector<uint64_t> seen(cap, kEmpty);  // per call: need() may run on two threads at once
    for (uint32_t r = u.row_begin; r < u.row_end; ++r) {
      const RowRecord& row = f.rows[r];
      for (uint32_t t = row.touch_begin; t < row.touch_begin + row.touch_count; ++t) {
        const uint64_t id = f.touches[t].id;
        size_t i = size_t((id * 0x9E3779B97F4A7C15ull) >> 20) & (cap - 1);
        while (seen[i] != kEmpty && seen[i] != id) i = (i + 1) & (cap - 1);
        if (seen[i] == id) continue;
        seen[i] = id;
        out->push_back(id);
      }
    }
  }

 private:
  static constexpr uint64_t kEmpty = ~uint64_t{0};
};
}  // namespace

std::unique_ptr<IPrefetcher> make_prefetch_oracle(const GridInfo& grid) {
  return std::make_unique<OraclePrefetcher>(grid);
}

}  // namespace volmem::replay
