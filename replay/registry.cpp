// The one explicit table of model implementations (models.h). Adding a model = one row here plus
// its file; nothing registers itself.
#include "models.h"

namespace volmem::replay {

const std::vector<ModelChoice>& model_registry() {
  static const std::vector<ModelChoice> table = {
      {ModelKind::kRdram, "fixed", "memory channel with a fixed request latency (rdram_fixed.cpp)"},
      {ModelKind::kRdram, "rowbuffer", "memory channel with row-buffer hit/miss latency (rdram_rowbuffer.cpp)"},
      {ModelKind::kMapper, "dense", "flat mapping table, one entry per sub-cube (mapper_dense.h)"},
      {ModelKind::kMapper, "sparse", "open-addressing mapping table, entries for touched sub-cubes only (mapper_sparse.h)"},
      {ModelKind::kPrefetcher, "oracle", "prefetch from the trace's sub-cube stream (prefetch_oracle.cpp)"},
      {ModelKind::kPrefetcher, "geometric", "prefetch by scan-converting the slice plane (prefetch_geometric.cpp)"},
      {ModelKind::kPostCache, "lru", "LRU post-cache per pipeline and unit (postcache_lru.h)"},
      {ModelKind::kPostCache, "fifo", "FIFO post-cache per pipeline and unit (postcache_fifo.h)"},
  };
  return table;
}

namespace {
const ModelChoice& row(ModelKind kind, const char* name) {
  for (const ModelChoice& m : model_registry())
    if (m.kind == kind && std::string(m.name) == name) return m;
  return model_registry().front();  // unreachable: every name used below is in the table
}
}  // namespace

bool use_sparse_mapper(const pb::MemoryConfig& c, const GridInfo& grid) {
  switch (c.cache().mapper()) {
    case pb::CacheConfig::DENSE: return false;
    case pb::CacheConfig::SPARSE: return true;
    default: return grid.subcube_count() > (uint64_t{1} << 24);
  }
}

std::vector<ModelChoice> choose_models(const pb::MemoryConfig& c, const GridInfo& grid) {
  std::vector<ModelChoice> out;
  out.push_back(row(ModelKind::kRdram, c.rdram().row_hit_ns() > 0 ? "rowbuffer" : "fixed"));
  out.push_back(row(ModelKind::kMapper, use_sparse_mapper(c, grid) ? "sparse" : "dense"));
  if (c.prefetch().mode() == pb::PrefetchConfig::ORACLE) out.push_back(row(ModelKind::kPrefetcher, "oracle"));
  if (c.prefetch().mode() == pb::PrefetchConfig::GEOMETRIC) out.push_back(row(ModelKind::kPrefetcher, "geometric"));
  if (c.post_cache().entries() > 0)
    out.push_back(row(ModelKind::kPostCache, c.post_cache().replacement() == pb::PostCacheConfig::FIFO ? "fifo" : "lru"));
  return out;
}

std::unique_ptr<IRdram> make_rdram(const pb::MemoryConfig& c) {
  return c.rdram().row_hit_ns() > 0 ? make_rdram_rowbuffer(c) : make_rdram_fixed(c);
}

std::unique_ptr<IPrefetcher> make_prefetcher(const pb::MemoryConfig& c, const GridInfo& grid,
                                             const pb::SliceGeometry& geometry) {
  switch (c.prefetch().mode()) {
    case pb::PrefetchConfig::ORACLE: return make_prefetch_oracle(grid);
    case pb::PrefetchConfig::GEOMETRIC: return make_prefetch_geometric(grid, geometry);
    default: return nullptr;
  }
}

}  // namespace volmem::replay
