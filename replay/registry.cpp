// The one explicit table of model implementations (models.h). Adding a model = one row here plus
// its file; nothing registers itself.
#include <stdexcept>

#include "models.h"

namespace volmem::replay {

namespace {

bool row_buffer(const ModelQuery& q) { return q.config.rdram().row_hit_ns() > 0; }

bool sparse_mapper(const ModelQuery& q) {
  switch (q.config.cache().mapper()) {
    case pb::CacheConfig::DENSE: return false;
    case pb::CacheConfig::SPARSE: return true;
    default: return q.grid.subcube_count() > (uint64_t{1} << 24);
  }
}

bool prefetch_mode(const ModelQuery& q, pb::PrefetchConfig::Mode mode) { return q.config.prefetch().mode() == mode; }

bool post_cache_with(const ModelQuery& q, bool fifo) {
  return q.reads_voxels && q.config.post_cache().entries() > 0 &&
         (q.config.post_cache().replacement() == pb::PostCacheConfig::FIFO) == fifo;
}

}  // namespace

const std::vector<ModelRow>& model_registry() {
  static const std::vector<ModelRow> table = {
      {.kind = ModelKind::kRdram, .name = "fixed",
       .description = "memory channel with a fixed request latency (rdram_fixed.cpp)",
       .chosen = [](const ModelQuery& q) { return !row_buffer(q); }, .make_rdram = make_rdram_fixed},
      {.kind = ModelKind::kRdram, .name = "rowbuffer",
       .description = "memory channel with row-buffer hit/miss latency (rdram_rowbuffer.cpp)",
       .chosen = row_buffer, .make_rdram = make_rdram_rowbuffer},
      {.kind = ModelKind::kMapper, .name = "dense",
       .description = "flat mapping table, one entry per sub-cube (mapper_dense.h)",
       .chosen = [](const ModelQuery& q) { return !sparse_mapper(q); }, .mapper = MapperKind::kDense},
      {.kind = ModelKind::kMapper, .name = "sparse",
       .description = "open-addressing mapping table, entries for touched sub-cubes only (mapper_sparse.h)",
       .chosen = sparse_mapper, .mapper = MapperKind::kSparse},
      {.kind = ModelKind::kPrefetcher, .name = "oracle",
       .description = "prefetch from the trace's sub-cube stream (prefetch_oracle.cpp)",
       .chosen = [](const ModelQuery& q) { return prefetch_mode(q, pb::PrefetchConfig::ORACLE); },
       .make_prefetcher = [](const GridInfo& g, const pb::SliceGeometry&) { return make_prefetch_oracle(g); }},
      {.kind = ModelKind::kPrefetcher, .name = "geometric",
       .description = "prefetch by scan-converting the slice plane (prefetch_geometric.cpp)",
       .chosen = [](const ModelQuery& q) { return prefetch_mode(q, pb::PrefetchConfig::GEOMETRIC); },
       .make_prefetcher = make_prefetch_geometric},
      {.kind = ModelKind::kPostCache, .name = "lru", .description = "LRU post-cache per pipeline and unit (postcache_lru.h)",
       .chosen = [](const ModelQuery& q) { return post_cache_with(q, false); }, .post_cache = PostCacheKind::kLru},
      {.kind = ModelKind::kPostCache, .name = "fifo", .description = "FIFO post-cache per pipeline and unit (postcache_fifo.h)",
       .chosen = [](const ModelQuery& q) { return post_cache_with(q, true); }, .post_cache = PostCacheKind::kFifo},
  };
  return table;
}

ChosenModels choose_models(const pb::MemoryConfig& c, const GridInfo& grid, bool reads_voxels) {
  ChosenModels out;
  const ModelQuery q{c, grid, reads_voxels};
  for (const ModelRow& row : model_registry()) {
    if (!row.chosen(q)) continue;
    if (out.of(row.kind)) throw std::logic_error(std::string("model registry: two rows chosen, the second ") + row.name);
    out.rows.push_back(&row);
  }
  if (!out.of(ModelKind::kRdram) || !out.of(ModelKind::kMapper))
    throw std::logic_error("model registry: no RDRAM channel or no mapper chosen");
  return out;
}

const ModelRow* ChosenModels::of(ModelKind kind) const {
  for (const ModelRow* row : rows)
    if (row->kind == kind) return row;
  return nullptr;
}

std::unique_ptr<IRdram> ChosenModels::make_rdram(const pb::MemoryConfig& c) const {
  return of(ModelKind::kRdram)->make_rdram(c);
}

std::unique_ptr<IPrefetcher> ChosenModels::make_prefetcher(const GridInfo& grid, const pb::SliceGeometry& geometry) const {
  const ModelRow* row = of(ModelKind::kPrefetcher);
  return row ? row->make_prefetcher(grid, geometry) : nullptr;
}

MapperKind ChosenModels::mapper() const { return of(ModelKind::kMapper)->mapper; }

PostCacheKind ChosenModels::post_cache() const {
  const ModelRow* row = of(ModelKind::kPostCache);
  return row ? row->post_cache : PostCacheKind::kNone;
}

std::unique_ptr<IRdram> make_rdram(const pb::MemoryConfig& c) {
  return choose_models(c, GridInfo{}, false).make_rdram(c);
}

}  // namespace volmem::replay
