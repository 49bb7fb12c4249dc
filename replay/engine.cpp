// Work units and the per-frame dispatch from config values to the concrete engine type.
#include "engine.h"

#include <algorithm>

#include "frame_summary.h"
#include "mapper_dense.h"
#include "mapper_sparse.h"
#include "postcache_fifo.h"
#include "postcache_lru.h"

namespace volmem::replay {

std::vector<WorkUnit> make_work_units(const FrameTrace& frame, uint32_t segment_rows) {
  struct SliceRange {
    uint32_t slice, begin, end;
  };
  std::vector<SliceRange> slices;
  for (uint32_t r = 0; r < frame.rows.size(); ++r) {
    if (slices.empty() || slices.back().slice != frame.rows[r].slice)
      slices.push_back({frame.rows[r].slice, r, r});
    slices.back().end = r + 1;
  }
  uint32_t height = frame.info.geometry().grid_height();
  for (const RowRecord& row : frame.rows) height = std::max(height, row.v + 1);
  std::vector<WorkUnit> units;
  auto add = [&](uint32_t slice, uint32_t seg, uint32_t v0, uint32_t v1, uint32_t b, uint32_t e) {
    WorkUnit u;
    u.slice = slice;
    u.segment = seg;
    u.v_begin = v0;
    u.v_end = v1;
    u.row_begin = b;
    u.row_end = e;
    // rows with samples only, as the FRAME_INFO summary and the Need lists count them (FORMAT.md §5): a
    // row without samples reads nothing, and must not shorten the row length of the read estimate
    for (uint32_t r = b; r < e; ++r) {
      u.samples += frame.rows[r].sample_count;
      u.rows += frame.rows[r].sample_count > 0;
    }
    if (u.samples > 0) units.push_back(u);
  };
  if (segment_rows == 0) {
    for (const SliceRange& s : slices) add(s.slice, 0, 0, height, s.begin, s.end);
    return units;
  }
  const uint32_t segments = (height + segment_rows - 1) / segment_rows;
  std::vector<uint32_t> cursor(slices.size());
  for (size_t i = 0; i < slices.size(); ++i) cursor[i] = slices[i].begin;
  for (uint32_t g = 0; g < segments; ++g) {
    const uint32_t v1 = std::min<uint64_t>(uint64_t(g + 1) * segment_rows, height);
    for (size_t i = 0; i < slices.size(); ++i) {
      const uint32_t b = cursor[i];
      uint32_t e = b;
      while (e < slices[i].end && frame.rows[e].v < v1) ++e;
      cursor[i] = e;
      add(slices[i].slice, g, g * segment_rows, v1, b, e);
    }
  }
  return units;
}

std::vector<WorkUnit> make_work_units_from_summary(const FrameTrace& frame) {
  const pb::FrameSummary& s = frame.info.summary();
  std::vector<WorkUnit> units(summary_unit_count(s));
  for (uint32_t w = 0; w < units.size(); ++w) {
    WorkUnit& u = units[w];
    u.slice = s.unit_slice(int(w));
    u.v_end = frame.info.geometry().grid_height();
    u.rows = s.unit_rows(int(w));
    u.samples = s.unit_samples(int(w));
    u.need_unit = w;
  }
  return units;
}

namespace {

template <class MapperT, class PostCacheT>
FrameResult run_with(const FrameSetup& s, EngineLevel level) {
  switch (level) {
    case EngineLevel::kData: return FrameEngine<MapperT, PostCacheT, true>(s).run_voxel();
    case EngineLevel::kTiming: return FrameEngine<MapperT, PostCacheT, false>(s).run_voxel();
    default: return FrameEngine<MapperT, NoPostCache, false>(s).run_subcube();
  }
}

// A one-entry post-cache is the same cache whatever its replacement (LRU = FIFO), with a faster type.
template <class MapperT>
FrameResult run_mapper(const FrameSetup& s, EngineLevel level, PostCacheKind pc) {
  if (pc != PostCacheKind::kNone && s.post_entries == 1) return run_with<MapperT, SingleEntryPostCache>(s, level);
  switch (pc) {
    case PostCacheKind::kLru: return run_with<MapperT, LruPostCache>(s, level);
    case PostCacheKind::kFifo: return run_with<MapperT, FifoPostCache>(s, level);
    default: return run_with<MapperT, NoPostCache>(s, level);
  }
}

}  // namespace

FrameResult run_frame(const FrameSetup& s, EngineLevel level, MapperKind mapper, PostCacheKind pc) {
  return mapper == MapperKind::kSparse ? run_mapper<SparseMapper>(s, level, pc) : run_mapper<DenseMapper>(s, level, pc);
}

}  // namespace volmem::replay
