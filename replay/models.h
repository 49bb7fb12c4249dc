// The kinds of model the replay engine is built from (MODEL.md), one small interface each:
//
//   IRdram      a unit's memory channel: latency of one fill (rdram_fixed.cpp, rdram_rowbuffer.cpp)
//   Mapper      sub-cube -> (generation, slot) table: a concept with two concrete classes
//               (mapper_dense.h, mapper_sparse.h); used as a template parameter so the hot loop
//               never makes a virtual call or (for the dense one) a hash lookup
//   IPrefetcher the Need list of a work unit (prefetch_oracle.cpp, prefetch_geometric.cpp)
//   PostCache   per-pipeline, per-unit voxel cache: a concept (postcache_lru.h, postcache_fifo.h)
//
// registry.cpp holds the one explicit table that maps config values to implementations; a replay
// asks it for the models the config enables, builds the RDRAM channel and prefetcher from the chosen
// rows and hands their mapper and post-cache tags to the engine, which resolves them to concrete
// types once per frame, before any sample is replayed.
#pragma once
#include <concepts>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "memory.pb.h"
#include "trace.pb.h"
#include "trace_model.h"

namespace volmem::replay {

// ---- RDRAM channel (MODEL.md §5) --------------------------------------------------------------
// Per-fill latency in cycles (request to first data, plus the SRAM write). Called once per fill.
class IRdram {
 public:
  virtual ~IRdram() = default;
  // Request to first data of the next fill, in bus ticks (rdram_channel.h); stateful: a row buffer
  // remembers the last fill. The SRAM store is not part of it (cache side).
  virtual uint64_t latency_ticks(uint64_t subcube_id) = 0;
  virtual void reset() = 0;                                  // frame start
};

// ns -> cycles as MODEL.md C1 prescribes.
uint64_t ns_to_cycles(double ns, double clock_mhz);
// ns -> bus ticks (1/4096 cycle, rdram_channel.h), rounded up.
uint64_t ns_to_ticks(double ns, double clock_mhz);
// Bytes one fill moves per unit: (n/2)^3 16-bit voxels rounded up to whole transfer granules.
uint64_t fill_bytes_per_unit(const pb::MemoryConfig& c);

std::unique_ptr<IRdram> make_rdram_fixed(const pb::MemoryConfig& c);
std::unique_ptr<IRdram> make_rdram_rowbuffer(const pb::MemoryConfig& c);

// ---- Mapper (DESIGN §2.4, MODEL.md §4, §9.2) --------------------------------------------------
struct Assignment {
  uint32_t gen = 0;
  uint32_t slot = 0;
  uint32_t tag = 0;  // work unit whose processing made it
};

struct MapperEntry {
  Assignment newest, older;
  uint8_t count = 0;        // assignments held (0, 1 or 2)
  bool read = false;        // read at least once in this frame (subcubes_touched)
  uint32_t need_stamp = 0;  // 1 + last work unit whose Need list holds it (dedup)
  void assign(const Assignment& a) {
    older = newest;
    newest = a;
    if (count < 2) ++count;
  }
  // MODEL.md §9.2 / C5: the newest assignment tagged <= unit, else the older one, else the newest.
  const Assignment& for_unit(uint32_t unit) const {
    if (newest.tag <= unit || count < 2) return newest;
    return older;
  }
};

template <class M>
concept Mapper = requires(M m, uint64_t id) {
  { m.find(id) } -> std::same_as<MapperEntry*>;    // null if the sub-cube has no entry
  { m.get(id) } -> std::same_as<MapperEntry&>;     // creates an empty entry if needed
  { m.memory_bytes() } -> std::convertible_to<uint64_t>;
};

// ---- Post-caches (DESIGN §2.5, MODEL.md §2) ---------------------------------------------------
// One cache per (pipeline, unit). Keys are voxel linear addresses; values the voxel (data mode).
template <class P>
concept PostCache = requires(P p, uint64_t key, uint16_t value, uint16_t* out) {
  { p.lookup(key, out) } -> std::same_as<bool>;    // hit? (LRU refreshes); *out = value on a hit
  { p.insert(key, value) };                         // after a miss
};

// ---- Prefetcher (DESIGN §2.4, MODEL.md §5) ----------------------------------------------------
struct WorkUnit {
  uint32_t slice = 0;
  uint32_t segment = 0;
  uint32_t v_begin = 0, v_end = 0;  // scanlines [v_begin, v_end) of the segment (whole slice: all)
  uint32_t row_begin = 0, row_end = 0;  // into FrameTrace::rows (both 0 when the rows are not decoded)
  uint32_t rows = 0;                    // rows with samples (from the FRAME_INFO summary without rows)
  uint64_t samples = 0;
  uint32_t need_unit = 0;               // its entry of FrameTrace::need_units (when the frame has Need lists)
};

class IPrefetcher {
 public:
  virtual ~IPrefetcher() = default;
  // Appends the sub-cubes work unit `unit` needs, in this prefetcher's order, without repeats. A pure
  // function of (frame, unit), called once per work unit, possibly from two threads at once for
  // different units (the timing level's generator thread computes lists ahead): no shared scratch.
  virtual void need(const FrameTrace& frame, const WorkUnit& unit, std::vector<uint64_t>* out) = 0;
};

// Memory unit u = (x&1) | (y&1)<<1 | (z&1)<<2 (DESIGN §2.1) holds, along axis a, the even one of a
// sample's two candidate voxels (b+1)&~1 when bit a of u is 0 and the odd one b|1 when it is 1 (b the
// base voxel). kUnitsOfCandidate[a][odd] is the mask of those units: the units whose voxel changes when
// that candidate changes. Every per-unit miss computation (generator, sub-cube and analytic levels)
// uses it.
inline constexpr uint8_t kUnitsOfCandidate[3][2] = {{0x55, 0xAA}, {0x33, 0xCC}, {0x0F, 0xF0}};

struct GridInfo {
  uint32_t dims[3] = {0, 0, 0};
  uint32_t n = 4;
  uint32_t grid[3] = {0, 0, 0};  // ceil(dims/n)
  uint64_t subcube_count() const { return uint64_t(grid[0]) * grid[1] * grid[2]; }
};

std::unique_ptr<IPrefetcher> make_prefetch_oracle(const GridInfo& grid);
std::unique_ptr<IPrefetcher> make_prefetch_geometric(const GridInfo& grid, const pb::SliceGeometry& geometry);

// The geometric scan conversion itself (prefetch_geometric.cpp), for the reference simulator too:
// the sub-cubes the part of slice `slice` with scanlines [v_begin, v_end) can touch, sorted by the
// grid row, then the grid column where the sub-cube's centre projects. Throws volmem::Error if the
// geometry is incomplete.
// How geometric_need() took its decisions (for tests: the fast path must be the one that runs): per
// sub-cube column near the rectangle, the overlap test and the a-range either from the affine values or
// by the definition (exact_column: a value too close to its threshold, or a scan whose tolerances are
// too loose to be usable at all); per listed sub-cube, its centre's grid row and column likewise.
struct GeometricScanCounts {
  uint64_t columns_affine = 0, columns_exact = 0;
  uint64_t keys_affine = 0, keys_exact = 0;  // keys of the affinely decided columns only
  bool scan_usable = false;                  // the last scan's affine form was usable
};
std::vector<uint64_t> geometric_need(const GridInfo& grid, const pb::SliceGeometry& geometry, uint32_t slice,
                                     uint32_t v_begin, uint32_t v_end, GeometricScanCounts* counts = nullptr);
// The same scan over the whole sub-cube column grid (geometric_need() scans only the columns near the
// work unit's rectangle): the plain form its fast one is tested against.
std::vector<uint64_t> geometric_need_whole_grid(const GridInfo& grid, const pb::SliceGeometry& geometry,
                                                uint32_t slice, uint32_t v_begin, uint32_t v_end);

// ---- The one registry table (registry.cpp) -----------------------------------------------------
// Each row says when it is chosen and how its model is built; a replay runs exactly the rows it
// chose and lists exactly those in the report.
enum class ModelKind { kRdram, kMapper, kPrefetcher, kPostCache };
// The engine's template arguments (engine.cpp dispatches on them once per frame).
enum class MapperKind { kDense, kSparse };
enum class PostCacheKind { kNone, kLru, kFifo };

struct ModelQuery {
  const pb::MemoryConfig& config;
  const GridInfo& grid;  // the AUTO mapper decides by the sub-cube count
  bool reads_voxels;     // false at the sub-cube level, which has no post-caches
};

struct ModelRow {
  ModelKind kind;
  const char* name;         // e.g. "rowbuffer", "sparse", "geometric", "lru"
  const char* description;  // for reports (models list)
  bool (*chosen)(const ModelQuery&);  // at most one row of a kind holds for a query
  // How the model is built, by kind: a factory (RDRAM, prefetcher) or the engine's tag (mapper, post-cache).
  std::unique_ptr<IRdram> (*make_rdram)(const pb::MemoryConfig&) = nullptr;
  std::unique_ptr<IPrefetcher> (*make_prefetcher)(const GridInfo&, const pb::SliceGeometry&) = nullptr;
  MapperKind mapper = MapperKind::kDense;
  PostCacheKind post_cache = PostCacheKind::kNone;
};

// The rows a query chose: one RDRAM channel and one mapper always, a prefetcher unless prefetch is
// NONE, a post-cache when post_cache.entries > 0 and the level reads voxels.
struct ChosenModels {
  std::vector<const ModelRow*> rows;  // in table order: the report's models list

  const ModelRow* of(ModelKind kind) const;  // null when no row of that kind was chosen
  std::unique_ptr<IRdram> make_rdram(const pb::MemoryConfig& c) const;  // c: the config chosen for
  std::unique_ptr<IPrefetcher> make_prefetcher(const GridInfo& grid, const pb::SliceGeometry& geometry) const;  // null: none
  MapperKind mapper() const;
  PostCacheKind post_cache() const;
};

ChosenModels choose_models(const pb::MemoryConfig& c, const GridInfo& grid, bool reads_voxels);
// The RDRAM channel the table chooses for a config (it depends on nothing else).
std::unique_ptr<IRdram> make_rdram(const pb::MemoryConfig& c);
// The full registry, for tests.
const std::vector<ModelRow>& model_registry();

}  // namespace volmem::replay
