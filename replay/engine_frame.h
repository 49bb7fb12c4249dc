// One frame's replay (MODEL.md §1-§8), templated on the concrete mapper and post-cache types so the
// per-sample loop makes no virtual call, no allocation and (with the dense mapper) no hash lookup.
// Voxel level (timing / data): a cycle loop over the P pipelines' chunks; work per sample is a base
// comparison and, when the base moved, 8 post-cache probes; sub-cube resolution (mapper, rotation,
// demand) only when a unit's voxel crosses into another sub-cube. Sub-cube level: lock-step steps
// with events only at first touches.
#pragma once
#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <cstdint>
#include <optional>
#include <type_traits>
#include <vector>

#include "image.h"
#include "memory_system.h"
#include "models.h"
#include "render_core.h"
#include "report.pb.h"
#include "volume.h"

namespace volmem::replay {

struct FrameSetup {
  const FrameTrace* frame = nullptr;
  GridInfo grid;
  MemoryParams mem;
  std::vector<WorkUnit> units;
  uint32_t pipelines = 1, ports = 1, post_entries = 0;
  bool fixed_lead = false;     // prefetch.lead FIXED_UNITS: `lookahead` units ahead; else bank space
  uint32_t lookahead = 0;
  uint64_t miss_restart = 0;   // cycles a demand miss adds to its fill's stored time (prefetch.miss_restart_ns)
  bool blocking = false;
  IPrefetcher* prefetcher = nullptr;  // null: demand fetch (prefetch NONE)
  IRdram* rdram = nullptr;
  uint64_t fill_bytes_all_units = 0;
  double clock_mhz = 200;
  // data mode
  const VolumeSource* volume = nullptr;
  const render::RenderSetup* render = nullptr;
  bool profile = false;        // one stats.profile entry per work unit (replay run --profile)
};

struct FrameResult {
  pb::FrameStats stats;
  std::vector<pb::HazardEvent> hazards;  // first kHazardLog
  Image image;
  uint64_t mapper_bytes = 0;
};

inline constexpr size_t kHazardLog = 16;

// Splits a frame's rows into work units (MODEL.md §1): slices, or (segment, slice) pairs.
std::vector<WorkUnit> make_work_units(const FrameTrace& frame, uint32_t segment_rows);

struct NoPostCache {
  explicit NoPostCache(uint32_t = 0) {}
  bool lookup(uint64_t, uint16_t*) { return false; }
  void insert(uint64_t, uint16_t) {}
};

// A post-cache of exactly one entry per unit: the engine tracks it as each unit's last coordinates.
struct SingleEntryPostCache {
  explicit SingleEntryPostCache(uint32_t = 1) {}
  bool lookup(uint64_t, uint16_t*) { return false; }
  void insert(uint64_t, uint16_t) {}
};

template <Mapper MapperT, class PostCacheT, bool kData>
class FrameEngine {
  static constexpr bool kSingle = std::is_same_v<PostCacheT, SingleEntryPostCache>;
  // Timing level generates each pipeline's samples ahead (DESIGN §6): which units miss their
  // post-cache and whether any missing unit's sub-cube changed depend only on the pipeline's own
  // sample sequence, never on time, so the cycle loop sees a precomputed mask per sample and runs
  // the sub-cube resolution only when a unit crossed into another sub-cube. Data mode takes the
  // plain per-sample path (post-cache values depend on time through hazards); tests hold the two
  // to the same cycles and stalls.
  static constexpr bool kFast = !kData;
  static constexpr uint32_t kBlock = 256;
  enum Action : uint8_t { kNothing = 0, kResolve = 1, kMerge = 2 };
  struct Generated {       // the base voxel is in Pipe::gen_b at the same index
    uint8_t miss;         // units that miss their post-cache
    uint8_t action;       // kResolve: the missing units `units` may not hit the sub-cube cached for
                          // them (the other missing ones do); kMerge: the units `units` moved into
                          // the sub-cube their sibling (unit ^ merge_xor) holds; nothing else changed
    uint8_t units, merge_xor;
  };

 public:
  explicit FrameEngine(const FrameSetup& s)
      : s_(s), mem_(s.mem, s.grid.subcube_count(), s.rdram) {
    const uint32_t n = s.grid.n;
    for (int a = 0; a < 3; ++a) {
      const uint32_t d = s.grid.dims[a];
      sc_[a].resize(d + 1);
      off_[a].resize(d + 1);
      key_[a].resize(d + 1);
      uint64_t sc_mul = a == 0 ? 1 : a == 1 ? s.grid.grid[0] : uint64_t(s.grid.grid[0]) * s.grid.grid[1];
      uint64_t key_mul = a == 0 ? 1 : a == 1 ? s.grid.dims[0] : uint64_t(s.grid.dims[0]) * s.grid.dims[1];
      uint32_t off_mul = a == 0 ? 1 : a == 1 ? n : n * n;
      for (uint32_t x = 0; x <= d; ++x) {
        const uint32_t xc = std::min(x, d - 1);  // voxel b+1 never exceeds dim-1 (renderer clip)
        sc_[a][x] = (xc / n) * sc_mul;
        off_[a][x] = (xc % n) * off_mul;
        key_[a][x] = xc * key_mul;
      }
    }
    n3_ = n * n * n;
    subcube_shift_ = std::has_single_bit(n) ? uint32_t(std::countr_zero(n)) : 0;  // n >= 2: 0 = not a power of 2
    uint32_t max_dim = std::max({s.grid.dims[0], s.grid.dims[1], s.grid.dims[2]});
    subcube_of_.resize(size_t(max_dim) + 2);
    for (uint32_t b = 0; b < subcube_of_.size(); ++b) subcube_of_[b] = b / n;
    narrow_ = (uint64_t(max_dim) + 1) << kFracBits < (uint64_t{1} << 31);
    pipes_.resize(s.pipelines);
    for (Pipe& p : pipes_)
      for (auto& pc : p.pc) pc = PostCacheT(std::max<uint32_t>(1, s.post_entries));
  }

  FrameResult run_voxel() {
    if constexpr (kData) comp_.emplace(*s_.render);
    uint64_t t = 0;
    for (uint32_t w = 0; w < s_.units.size(); ++w) {
      prefetch_at_unit_start(w, t);
      t = run_voxel_unit(w, t);
    }
    finish_stats(t);
    if constexpr (kData) result_.image = comp_->finish();
    return std::move(result_);
  }

  FrameResult run_subcube() {
    uint64_t t = 0;
    for (uint32_t w = 0; w < s_.units.size(); ++w) {
      prefetch_at_unit_start(w, t);
      t = run_subcube_unit(w, t);
    }
    finish_stats(t);
    result_.stats.set_main_cache_reads(8 * samples_);
    result_.stats.set_post_cache_hits(0);
    result_.stats.set_max_unit_reads(samples_);
    return std::move(result_);
  }

 private:
  struct Pipe {
    // cursor over the chunk's samples
    uint32_t row = 0, run = 0, col = 0, run_end = 0;
    int64_t x = 0, y = 0, z = 0;
    uint64_t left = 0;  // samples the cursor has not yet passed
    uint64_t todo = 0;  // samples of the chunk not yet completed
    // sample in progress
    bool in_progress = false;
    uint8_t miss = 0, rem = 0;
    uint32_t bx = 0, by = 0, bz = 0;
    bool have_last = false;
    uint64_t key[8] = {};
    uint64_t read_id[8] = {};
    uint32_t read_slot[8] = {};
    uint32_t read_off[8] = {};
    uint16_t uval[8] = {};                  // data mode: the value each unit delivered
    // single-entry post-caches: each unit's last voxel (~0: none yet) and, fast path, its sub-cube
    uint32_t cx[2] = {~0u, ~0u}, cy[2] = {~0u, ~0u}, cz[2] = {~0u, ~0u};
    uint32_t gen_base[3] = {};  // fast path: the base of the last generated sample
    bool gen_started = false;
    uint64_t verified_timed[8] = {}, verified_until[8] = {};
    // resolved sub-cube per unit (valid for one work unit: epoch)
    uint64_t cached_id[8] = {};
    uint32_t cached_slot[8] = {}, cached_gen[8] = {}, cached_epoch[8] = {};
    PostCacheT pc[8];
    uint64_t contention = 0, last_done = 0, samples = 0;
    // Summary of verified_*: every unit in ok_mask was verified at timed count ok_timed and stays
    // verified before cycle ok_until, so a sample missing only those units needs no slot check.
    uint8_t ok_mask = 0;
    uint64_t ok_timed = 0, ok_until = 0;
    // Timing fast path: samples generated ahead of the cycle loop (see generate()).
    uint64_t gen_id[8] = {};
    uint8_t gen_valid = 0;
    uint32_t blk_pos = 0, blk_len = 0;
    Generated block[kBlock];
    uint32_t gen_b[3][kBlock];  // base voxel of each generated sample, per axis
  };
  struct Frozen {
    uint64_t demand_miss = 0, bank_wait = 0, bandwidth = 0, write_block = 0;
  };

  // ---- prefetch ----
  void prefetch_at_unit_start(uint32_t w, uint64_t t) {
    if (!s_.prefetcher) return;
    const uint32_t U = uint32_t(s_.units.size());
    auto process = [&](uint32_t u) {
      need_.clear();
      s_.prefetcher->need(*s_.frame, s_.units[u], &need_);
      mem_.process(u, need_, t);
    };
    if (!s_.fixed_lead) {
      // Bank-space lead (MODEL.md §5, DESIGN §2.4): the unit about to be rendered, then the following
      // ones while the next fill would still go into the writable bank. The unit that overflows it is
      // taken too (its remaining fills open the next bank) and the prefetcher stops there until a
      // rotation makes that bank writable.
      while (prefetched_ < U && (prefetched_ <= w || mem_.next_fill_gen() <= mem_.writable_gen())) process(prefetched_++);
    } else if (w == 0) {
      for (uint32_t u = 0; u <= s_.lookahead && u < U; ++u) process(u);
    } else if (uint64_t(w) + s_.lookahead < U) {
      process(w + s_.lookahead);
    }
  }

  // ---- shared: resolve the sub-cubes a sample reads, with demand fetch and rotation ----
  // ids: distinct, sorted. Writes the assignment of each into out[]. May advance c (global freeze).
  void resolve(const uint64_t* ids, int count, uint32_t w, uint64_t& c, Assignment* out, Frozen& fz) {
    bool missing[8] = {};
    bool any_missing = false;
    for (int i = 0; i < count; ++i) {
      const MapperEntry* e = mem_.mapper.find(ids[i]);
      missing[i] = !e || e->count == 0 || (!s_.prefetcher && !mem_.valid(e->newest));
      any_missing |= missing[i];
    }
    uint64_t demand_done = c;
    for (int i = 0; i < count; ++i) {
      if (!missing[i]) continue;
      mem_.demand(ids[i], w, c);
      if (!s_.prefetcher) demand_done = std::max(demand_done, mem_.last_fill_done() + s_.miss_restart);
    }
    uint32_t max_gen = 0;
    for (int i = 0; i < count; ++i) {
      MapperEntry& e = mem_.mapper.get(ids[i]);
      out[i] = s_.prefetcher ? e.for_unit(w) : e.newest;
      max_gen = std::max(max_gen, out[i].gen);
      if (!e.read) {
        e.read = true;
        ++touched_;
      }
    }
    if (!s_.prefetcher) {
      if (demand_done > c) {
        fz.demand_miss += demand_done - c;
        c = demand_done;
      }
      return;
    }
    while (max_gen >= mem_.writable_gen()) {
      const Wait wt = mem_.rotate(c);
      if (any_missing) {
        fz.demand_miss += wt.end - c;
      } else {
        fz.bank_wait += wt.bank_wait;
        fz.bandwidth += wt.bandwidth;
      }
      c = wt.end;
    }
    if (any_missing) {  // the pipeline's stall and restart after a late prefetch's demand fill (§7)
      fz.demand_miss += s_.miss_restart;
      c += s_.miss_restart;
    }
  }

  void skip_write_block(uint64_t& c, Frozen& fz) {
    if (!s_.blocking) return;
    for (uint64_t e = mem_.write_block_end(c); e > c; e = mem_.write_block_end(c)) {
      fz.write_block += e - c;
      c = e;
    }
  }

  void check_read(uint64_t id, uint32_t slot, uint64_t c, uint32_t slice) {
    const uint64_t held = mem_.content(slot, c);
    if (held == id) return;
    ++hazards_;
    if (result_.hazards.size() < kHazardLog) {
      pb::HazardEvent h;
      h.set_frame(s_.frame->info.frame());
      h.set_slice(slice);
      h.set_subcube(id);
      h.set_bank(mem_.bank_of(slot));
      h.set_slot(mem_.slot_of(slot));
      h.set_found(held == kNoSubcube ? UINT64_MAX : held);
      result_.hazards.push_back(h);
    }
  }

  // Data mode: the voxel at offset `off` of whatever the slot holds now (0 if never written).
  uint16_t read_value(uint32_t slot, uint32_t off) {
    SlotState& st = mem_.slots[slot];
    if (st.current == kNoSubcube) return 0;
    if (slot_data_.size() < (size_t(slot) + 1) * n3_)  // grows with the slots actually used
      slot_data_.resize(std::max(slot_data_.size() * 2, (size_t(slot) + 1) * n3_));
    uint16_t* buf = &slot_data_[size_t(slot) * n3_];
    if (st.loaded != st.current) load_subcube(st.current, buf), st.loaded = st.current;
    return buf[off];
  }

  void load_subcube(uint64_t id, uint16_t* buf) {
    const GridInfo& g = s_.grid;
    const uint32_t n = g.n;
    const uint32_t ix = uint32_t(id % g.grid[0]), iy = uint32_t((id / g.grid[0]) % g.grid[1]),
                   iz = uint32_t(id / (uint64_t(g.grid[0]) * g.grid[1]));
    const uint32_t x0 = ix * n, y0 = iy * n, z0 = iz * n;
    const uint32_t sx = std::min(n, g.dims[0] - x0), sy = std::min(n, g.dims[1] - y0), sz = std::min(n, g.dims[2] - z0);
    box_.resize(size_t(sx) * sy * sz);
    s_.volume->read_box(x0, y0, z0, sx, sy, sz, box_.data());
    std::fill(buf, buf + n3_, uint16_t(0));
    for (uint32_t z = 0; z < sz; ++z)
      for (uint32_t y = 0; y < sy; ++y)
        for (uint32_t x = 0; x < sx; ++x) buf[x + n * (y + n * z)] = box_[x + sx * (y + size_t(sy) * z)];
  }

  // ---- voxel level ----
  void seek(Pipe& p, const WorkUnit& u, uint64_t ordinal) {
    const FrameTrace& f = *s_.frame;
    uint32_t r = u.row_begin;
    while (ordinal >= f.rows[r].sample_count) ordinal -= f.rows[r++].sample_count;
    const RowRecord& row = f.rows[r];
    uint32_t k = 0;
    while (ordinal >= f.runs[row.run_begin + k].length) ordinal -= f.runs[row.run_begin + k++].length;
    set_run(p, r, k, uint32_t(ordinal));
  }
  void set_run(Pipe& p, uint32_t r, uint32_t k, uint32_t within) {
    const RowRecord& row = s_.frame->rows[r];
    const ColumnRun& run = s_.frame->runs[row.run_begin + k];
    p.row = r;
    p.run = k;
    p.col = run.begin + within;
    p.run_end = run.begin + run.length;
    p.x = row.p0[0] + int64_t(p.col) * row.step[0];
    p.y = row.p0[1] + int64_t(p.col) * row.step[1];
    p.z = row.p0[2] + int64_t(p.col) * row.step[2];
  }
  void advance(Pipe& p) {
    if (--p.left == 0) return;
    const RowRecord& row = s_.frame->rows[p.row];
    if (++p.col < p.run_end) {
      p.x += row.step[0];
      p.y += row.step[1];
      p.z += row.step[2];
      return;
    }
    uint32_t r = p.row, k = p.run + 1;
    while (k >= s_.frame->rows[r].run_count) {
      ++r;
      k = 0;
    }
    set_run(p, r, k, 0);
  }

  // Which of the 8 units miss their post-cache for the sample with base (bx, by, bz) (MODEL.md §2,
  // §9.1), advancing the post-caches: per axis, unit u's voxel is the even (u bit 0) or odd (u bit 1)
  // one of {b, b+1}, so the 8 units' coordinates come from 2 candidates per axis. Plain path: the
  // misses are inserted when the sample completes; fast path: at once (same order per pipeline).
  uint8_t post_cache_misses(Pipe& p, uint32_t bx, uint32_t by, uint32_t bz) {
    if (p.have_last && bx == p.bx && by == p.by && bz == p.bz && s_.post_entries > 0)
      return 0;  // same base: every unit's voxel is its post-cache's newest entry
    p.bx = bx;
    p.by = by;
    p.bz = bz;
    const uint32_t cx[2] = {(bx + 1) & ~1u, bx | 1u}, cy[2] = {(by + 1) & ~1u, by | 1u},
                   cz[2] = {(bz + 1) & ~1u, bz | 1u};
    uint8_t miss = 0;
    if constexpr (kSingle) {
      // One entry per unit: a unit misses exactly when its voxel coordinate changed on some axis.
      miss = p.have_last ? uint8_t((cx[0] != p.cx[0] ? 0x55 : 0) | (cx[1] != p.cx[1] ? 0xAA : 0) |
                                   (cy[0] != p.cy[0] ? 0x33 : 0) | (cy[1] != p.cy[1] ? 0xCC : 0) |
                                   (cz[0] != p.cz[0] ? 0x0F : 0) | (cz[1] != p.cz[1] ? 0xF0 : 0))
                         : uint8_t(0xFF);
      for (int i = 0; i < 2; ++i) p.cx[i] = cx[i], p.cy[i] = cy[i], p.cz[i] = cz[i];
    } else {
      const uint64_t kx[2] = {cx[0], cx[1]}, ky[2] = {key_[1][cy[0]], key_[1][cy[1]]},
                     kz[2] = {key_[2][cz[0]], key_[2][cz[1]]};
      for (uint32_t u = 0; u < 8; ++u) {
        const uint64_t key = kx[u & 1] + ky[(u >> 1) & 1] + kz[u >> 2];
        p.key[u] = key;
        uint16_t v;
        if (s_.post_entries > 0 && p.pc[u].lookup(key, &v)) {
          if constexpr (kData) p.uval[u] = v;
          continue;
        }
        miss |= uint8_t(1u << u);
        if constexpr (kFast)
          if (s_.post_entries > 0) p.pc[u].insert(key, 0);
      }
    }
    p.have_last = true;
    return miss;
  }

  // The sub-cubes of the 8 units' voxels for base (bx, by, bz): id of unit u =
  // ix[u & 1] + iy[(u >> 1) & 1] + iz[u >> 2].
  struct UnitSubcubes {
    uint64_t ix[2], iy[2], iz[2];
    uint64_t id(uint32_t u) const { return ix[u & 1] + iy[(u >> 1) & 1] + iz[u >> 2]; }
  };
  UnitSubcubes unit_subcubes(uint32_t bx, uint32_t by, uint32_t bz) const {
    return {{sc_[0][(bx + 1) & ~1u], sc_[0][bx | 1u]},
            {sc_[1][(by + 1) & ~1u], sc_[1][by | 1u]},
            {sc_[2][(bz + 1) & ~1u], sc_[2][bz | 1u]}};
  }

  // Plain path: a sample is about to be processed: find its post-cache misses and resolve them.
  void take(Pipe& p, uint32_t w, uint64_t& c, Frozen& fz) {
    p.in_progress = true;
    p.miss = p.rem =
        post_cache_misses(p, uint32_t(p.x >> kFracBits), uint32_t(p.y >> kFracBits), uint32_t(p.z >> kFracBits));
    if (p.miss) resolve_reads(p, p.miss, w, c, fz);
  }

  // Fast path: the next generated sample; resolution only if a missing unit changed sub-cube.
  void take_generated(Pipe& p, uint32_t w, uint64_t& c, Frozen& fz) {
    if (p.blk_pos == p.blk_len) generate(p);
    const uint32_t at = p.blk_pos++;
    const Generated& g = p.block[at];
    p.in_progress = true;
    p.miss = p.rem = g.miss;
    if (g.action == kResolve) {
      load_base(p, at);
      resolve_reads(p, g.units, w, c, fz);
    } else if (g.action == kMerge) {
      merge_from_siblings(p, g.units, g.merge_xor);
    }
  }

  // The base voxel of generated sample `at`, where resolve_reads() / known_reads() look for it.
  void load_base(Pipe& p, uint32_t at) {
    p.bx = p.gen_b[0][at];
    p.by = p.gen_b[1][at];
    p.bz = p.gen_b[2][at];
  }

  // The units in `units` moved into the sub-cube their sibling (u ^ x) holds, resolved in this work
  // unit: resolve_reads() would find the sibling's assignment (stable within the unit, MODEL.md
  // §9.2) and no rotation to wait for, so copy it with the sibling's slot check.
  void merge_from_siblings(Pipe& p, uint8_t units, uint8_t x) {
    for (uint32_t m = units; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m)), v = u ^ x;
      p.cached_id[u] = p.cached_id[v];
      p.cached_gen[u] = p.cached_gen[v];
      p.cached_slot[u] = p.cached_slot[v];
      p.cached_epoch[u] = epoch_;
      p.verified_timed[u] = p.verified_timed[v];
      p.verified_until[u] = p.verified_until[v];
    }
    // each moved unit takes its sibling's summary bit: siblings sit x below (odd side) or above
    const bool odd_side = (std::countr_zero(units) & x) != 0;
    const uint8_t from = odd_side ? uint8_t(p.ok_mask << x) : uint8_t(p.ok_mask >> x);
    p.ok_mask = uint8_t((p.ok_mask & ~units) | (from & units));
  }

  // Generates the pipeline's next samples (at most kBlock) from its cursor, a run at a time. The
  // action replays the cache test of known_reads() (cached_id / cached_epoch) on the generator's own
  // copy, which sees the same reads in the same order; without a prefetcher that test also depends
  // on time (the valid flag), so every sample with a miss is resolved.
  void generate(Pipe& p) {
    uint32_t k = 0;
    while (k < kBlock && p.left > 0) {
      const RowRecord& row = s_.frame->rows[p.row];
      const uint32_t count = uint32_t(std::min<uint64_t>({uint64_t(p.run_end - p.col), p.left, uint64_t(kBlock - k)}));
      if (kSingle && narrow_) {
        if (subcube_shift_) generate_single<true>(p, row, count, k);
        else generate_single<false>(p, row, count, k);
      } else {
        generate_general(p, row, count, k);
      }
      k += count;
      skip(p, row, count);
    }
    p.blk_pos = 0;
    p.blk_len = k;
  }

  // Moves the cursor `count` samples on within its run (to the next run if it ends there).
  void skip(Pipe& p, const RowRecord& row, uint32_t count) {
    p.left -= count;
    p.col += count;
    p.x += int64_t(count) * row.step[0];
    p.y += int64_t(count) * row.step[1];
    p.z += int64_t(count) * row.step[2];
    if (p.left == 0 || p.col < p.run_end) return;
    uint32_t r = p.row, k = p.run + 1;
    while (k >= s_.frame->rows[r].run_count) {
      ++r;
      k = 0;
    }
    set_run(p, r, k, 0);
  }

  // Single-entry post-caches, per axis from the base b and the previous base pb: the even
  // candidate (b+1)&~1 changes iff (b+1)^(pb+1) > 1, the odd one b|1 iff b^pb > 1 (so a unit misses
  // iff one of its coordinates changed); for even n the even candidate lies in sub-cube (b+1)/n and
  // the odd one in b/n, so a unit's sub-cube changed iff one of those changed. kPow2: n = 1 << shift.
  // Each axis is one pass over the run in 32-bit arithmetic (positions < 2^31: narrow_), which the
  // compiler vectorises; a last scalar pass turns the bits into masks and actions.
  // kPow2: `sub` is log2 n; else it is unused and q maps b -> b / n.
  template <bool kPow2, int A>
  static uint32_t axis_bits(uint32_t b, uint32_t pb, uint32_t sub, const uint32_t* q) {
    const uint32_t e = (b + 1) ^ (pb + 1), o = b ^ pb;
    uint32_t v = uint32_t(e > 1) << (2 * A) | uint32_t(o > 1) << (2 * A + 1);  // bits 0-5: candidate changed
    if constexpr (kPow2) {  // bits 6-11: candidate's sub-cube changed; 12-14: candidates in two sub-cubes
      v |= uint32_t((e >> sub) != 0) << (6 + 2 * A) | uint32_t((o >> sub) != 0) << (7 + 2 * A) |
           uint32_t(((b + 1) & ((1u << sub) - 1)) == 0) << (12 + A);
    } else {
      v |= uint32_t(q[b + 1] != q[pb + 1]) << (6 + 2 * A) | uint32_t(q[b] != q[pb]) << (7 + 2 * A) |
           uint32_t(q[b + 1] != q[b]) << (12 + A);
    }
    return v;
  }

  template <bool kPow2, int A>
  void axis_pass(Pipe& p, int64_t pos, int64_t step, uint32_t count, uint32_t at) {
    uint32_t* __restrict base = p.gen_b[A] + at;
    uint16_t* __restrict bits = scratch_bits_;
    const uint32_t sub = subcube_shift_;
    const uint32_t* q = subcube_of_.data();
    const uint32_t x0 = uint32_t(pos), dx = uint32_t(step);  // mod 2^32: exact while positions < 2^31
    // The run's first sample follows the pipeline's previous sample (a position x0 - dx may not exist).
    base[0] = x0 >> kFracBits;
    const uint16_t v0 = uint16_t(axis_bits<kPow2, A>(base[0], p.gen_base[A], sub, q));
    bits[0] = A == 0 ? v0 : uint16_t(bits[0] | v0);
    uint32_t px = x0, x = x0 + dx;
    for (uint32_t i = 1; i < count; ++i, px = x, x += dx) {
      const uint32_t b = x >> kFracBits, pb = px >> kFracBits;
      base[i] = b;
      const uint16_t v = uint16_t(axis_bits<kPow2, A>(b, pb, sub, q));
      bits[i] = A == 0 ? v : uint16_t(bits[i] | v);
    }
  }

  template <bool kPow2>
  void generate_single(Pipe& p, const RowRecord& row, uint32_t count, uint32_t at) {
    static_assert(kBlock < 65536);
    if (count == 0) return;
    axis_pass<kPow2, 0>(p, p.x, row.step[0], count, at);
    axis_pass<kPow2, 1>(p, p.y, row.step[1], count, at);
    axis_pass<kPow2, 2>(p, p.z, row.step[2], count, at);
    Generated* out = p.block + at;
    uint8_t first = p.gen_started ? 0 : 0xFF;  // the frame's first sample misses everywhere
    uint8_t valid = p.gen_valid;
    const bool prefetch = s_.prefetcher != nullptr;
    uint64_t reads_lo = 0, reads_hi = 0;  // count <= kBlock fits the 16-bit lanes
    uint32_t i = 0;
    for (; i < count && (valid != 0xFF || !prefetch); ++i) {
      const uint32_t bits = scratch_bits_[i];
      const uint8_t miss = kMovedUnits[bits & 63] | first;
      first = 0;
      const MoveAction& m = kMoveActions[bits >> 6];
      Generated& g = out[i];
      g.miss = miss;
      g.units = (prefetch ? (m.units | uint8_t(~valid)) : 0xFF) & miss;
      g.action = g.units ? kResolve : kNothing;
      reads_lo += kSpread[0][miss];
      reads_hi += kSpread[1][miss];
      if (prefetch && m.action == kMerge) {
        // A merge only if the siblings were resolved in this work unit and every other missing
        // unit is cached.
        const bool odd_side = (std::countr_zero(m.units) & m.merge_xor) != 0;
        const uint8_t siblings = odd_side ? uint8_t(m.units >> m.merge_xor) : uint8_t(m.units << m.merge_xor);
        if ((valid & siblings) == siblings && (uint8_t(~valid) & miss & uint8_t(~m.units)) == 0) {
          g.action = kMerge;
          g.units = m.units;
          g.merge_xor = m.merge_xor;
        }
      }
      valid |= miss;
    }
    // Prefetch on and every unit cached in this work unit (the usual case after its first
    // samples): the loop above reduces to kMoveActions' entry, without the per-sample tests of
    // validity (a separate loop because this is the hottest one of the timing level).
    for (; i < count; ++i) {
      const uint32_t bits = scratch_bits_[i];
      const uint8_t miss = kMovedUnits[bits & 63] | first;
      first = 0;
      const MoveAction& m = kMoveActions[bits >> 6];
      Generated& g = out[i];
      g.miss = miss;
      g.action = m.action;
      g.units = m.units;
      g.merge_xor = m.merge_xor;
      reads_lo += kSpread[0][miss];
      reads_hi += kSpread[1][miss];
    }
    for (int a = 0; a < 3; ++a) p.gen_base[a] = p.gen_b[a][at + count - 1];
    add_unit_reads(reads_lo, reads_hi);
    p.gen_started = true;
    p.gen_valid = valid;
  }

  // Units whose sub-cube changed, from the moved-candidate bits of generate_single().
  static constexpr auto kMovedUnits = [] {
    std::array<uint8_t, 64> t{};
    constexpr uint8_t units[6] = {0x55, 0xAA, 0x33, 0xCC, 0x0F, 0xF0};
    for (uint32_t m = 0; m < 64; ++m)
      for (int j = 0; j < 6; ++j)
        if (m >> j & 1) t[m] |= units[j];
    return t;
  }();

  // The action of a sample from its moved-candidate bits (low 6) and split axes (high 3), i.e. bits >> 6
  // of generate_single(), when every unit is cached: resolve the units whose sub-cube changed (they
  // always miss), or, when a single candidate moved into the sub-cube its axis's other candidate
  // holds (that axis not split), merge them from their siblings.
  struct MoveAction {
    uint8_t action, units, merge_xor;
  };
  static constexpr auto kMoveActions = [] {
    std::array<MoveAction, 512> t{};
    for (uint32_t k = 0; k < 512; ++k) {
      const uint32_t mc = k & 63, split = k >> 6;
      const uint8_t moved = kMovedUnits[mc];
      t[k] = {moved ? uint8_t(kResolve) : uint8_t(kNothing), moved, 0};
      if (mc && (mc & (mc - 1)) == 0) {
        const int j = std::countr_zero(mc), axis = j >> 1;
        if (!(split >> axis & 1)) t[k] = {uint8_t(kMerge), moved, uint8_t(1u << axis)};
      }
    }
    return t;
  }();

  void generate_general(Pipe& p, const RowRecord& row, uint32_t count, uint32_t at) {
    int64_t x = p.x, y = p.y, z = p.z;
    for (uint32_t i = 0; i < count; ++i, x += row.step[0], y += row.step[1], z += row.step[2]) {
      Generated& g = p.block[at + i];
      const uint32_t bx = p.gen_b[0][at + i] = uint32_t(x >> kFracBits);
      const uint32_t by = p.gen_b[1][at + i] = uint32_t(y >> kFracBits);
      const uint32_t bz = p.gen_b[2][at + i] = uint32_t(z >> kFracBits);
      g.miss = post_cache_misses(p, bx, by, bz);
      g.action = kNothing;
      add_unit_reads(kSpread[0][g.miss], kSpread[1][g.miss]);
      if (!g.miss) continue;
      if (!s_.prefetcher) {
        g.action = kResolve;
        g.units = g.miss;
        continue;
      }
      const UnitSubcubes sc = unit_subcubes(bx, by, bz);
      g.units = 0;
      for (uint32_t m = g.miss; m; m &= m - 1) {
        const uint32_t u = uint32_t(std::countr_zero(m));
        const uint64_t id = sc.id(u);
        if (!(p.gen_valid >> u & 1) || p.gen_id[u] != id) g.units |= uint8_t(1u << u);
        p.gen_id[u] = id;
      }
      if (g.units) g.action = kResolve;
      p.gen_valid |= g.miss;
    }
  }

  // Resolves the sub-cubes of the sample's post-cache misses (p.miss at base p.bx/by/bz) that are not
  // cached for their unit in this work unit: demand fetch, rotation (MODEL.md §5, §7, §9.3).
  void resolve_reads(Pipe& p, uint8_t units, uint32_t w, uint64_t& c, Frozen& fz) {
    uint64_t pending[8];
    const int npending = known_reads(p, units, pending);
    if (npending == 0) return;
    std::sort(pending, pending + npending);
    Assignment a[8];
    resolve(pending, npending, w, c, a, fz);
    if (s_.prefetcher)
      for (int i = 0; i < npending; ++i)
        recent_[recent_index(pending[i])] = {pending[i], epoch_, a[i].gen, mem_.slot_index(a[i]), ~uint64_t{0}, 0};
    for (uint32_t m = units; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m));
      for (int i = 0; i < npending; ++i) {
        if (pending[i] != p.read_id[u]) continue;
        p.cached_id[u] = pending[i];
        p.cached_gen[u] = a[i].gen;
        p.cached_slot[u] = mem_.slot_index(a[i]);
        p.cached_epoch[u] = epoch_;
        p.verified_timed[u] = ~uint64_t{0};
        p.ok_mask &= uint8_t(~(1u << u));
      }
    }
  }

  // The part of resolve_reads() that needs no memory-system action: reads served by the unit's
  // cached sub-cube or by one resolved earlier in this work unit. Puts the distinct rest in
  // pending[] and returns how many; idempotent, so it may run again on the same sample.
  // `units`: the missing units to look at (the others are known to hit their cached sub-cube).
  int known_reads(Pipe& p, uint8_t units, uint64_t* pending) {
    const UnitSubcubes sc = unit_subcubes(p.bx, p.by, p.bz);
    int npending = 0;
    for (uint32_t m = units; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m));
      const uint64_t id = sc.id(u);
      p.read_id[u] = id;
      if constexpr (kData) {
        const uint32_t cx[2] = {(p.bx + 1) & ~1u, p.bx | 1u}, cy[2] = {(p.by + 1) & ~1u, p.by | 1u},
                       cz[2] = {(p.bz + 1) & ~1u, p.bz | 1u};
        p.read_off[u] = off_[0][cx[u & 1]] + off_[1][cy[(u >> 1) & 1]] + off_[2][cz[u >> 2]];
      }
      if (p.cached_id[u] == id && p.cached_epoch[u] == epoch_ &&
          (s_.prefetcher || mem_.valid(Assignment{p.cached_gen[u], 0, 0})))
        continue;
      if (s_.prefetcher) {
        // With a prefetcher, a sub-cube resolved once in this work unit keeps its assignment for the
        // rest of it (the prefetcher runs only at unit starts, a demand fill happens only to an
        // unassigned sub-cube) and needs no rotation again: reuse it, with its slot check.
        const Resolved& r = recent_[recent_index(id)];
        if (r.id == id && r.epoch == epoch_) {
          p.cached_id[u] = id;
          p.cached_gen[u] = r.gen;
          p.cached_slot[u] = r.slot;
          p.cached_epoch[u] = epoch_;
          p.verified_timed[u] = r.verified_timed;
          p.verified_until[u] = r.verified_until;
          if (r.verified_timed == p.ok_timed) {  // keeps the summary's invariant (verify_reads)
            p.ok_mask |= uint8_t(1u << u);
            p.ok_until = std::min(p.ok_until, r.verified_until);
          } else {
            p.ok_mask &= uint8_t(~(1u << u));
          }
          continue;
        }
      }
      bool seen = false;
      for (int i = 0; i < npending; ++i) seen |= pending[i] == id;
      if (!seen) pending[npending++] = id;
    }
    return npending;
  }

  // The sample completes in cycle c: its slot checks (hazards), data-mode values and compositing.
  void complete(Pipe& p, uint64_t c, uint32_t slice) {
    const uint8_t miss = p.miss;
    const uint64_t timed = mem_.timed_count();
    if (miss && ((miss & ~p.ok_mask) || p.ok_timed != timed || c >= p.ok_until)) verify_reads(p, c, slice);
    if constexpr (kData) {
      for (uint32_t u = 0; u < 8; ++u) {
        if (!(miss >> u & 1)) continue;
        const uint16_t v = p.uval[u] = read_value(p.cached_slot[u], p.read_off[u]);
        if constexpr (!kSingle)
          if (s_.post_entries > 0) p.pc[u].insert(p.key[u], v);
      }
    }
    if constexpr (kData) {
      add_unit_reads(kSpread[0][miss], kSpread[1][miss]);  // the fast path counts when it generates
      const RowRecord& row = s_.frame->rows[p.row];
      const uint32_t bp = (p.bx & 1) | (p.by & 1) << 1 | (p.bz & 1) << 2;
      uint16_t vox[8];
      for (uint32_t u = 0; u < 8; ++u) vox[u ^ bp] = p.uval[u];
      comp_->begin_row(row.slice, row.v);
      comp_->add_sample(vox, p.x, p.y, p.z, p.col);
    }
    p.in_progress = false;
    p.last_done = c;
    ++p.samples;
    --p.todo;
    if constexpr (!kFast) advance(p);
  }

  // Slot checks of the sample's reads. A unit's check is cached until a new fill is timed or the
  // content it verified expires; ok_mask / ok_until summarise those caches for complete().
  void verify_reads(Pipe& p, uint64_t c, uint32_t slice) {
    const uint64_t timed = mem_.timed_count();
    for (uint32_t u = 0; u < 8; ++u) {
      if (!(p.miss >> u & 1)) continue;
      if (p.verified_timed[u] == timed && c < p.verified_until[u]) continue;
      check_read(p.cached_id[u], p.cached_slot[u], c, slice);
      const SlotState& st = mem_.slots[p.cached_slot[u]];
      const bool holds = st.current == p.cached_id[u];
      p.verified_timed[u] = holds ? timed : ~uint64_t{0};
      p.verified_until[u] = !holds ? 0 : st.pending == kNoSubcube ? UINT64_MAX : st.pending_done;
      if (s_.prefetcher) {
        Resolved& r = recent_[recent_index(p.cached_id[u])];
        if (r.id == p.cached_id[u] && r.epoch == epoch_ && r.slot == p.cached_slot[u])
          r.verified_timed = p.verified_timed[u], r.verified_until = p.verified_until[u];
      }
    }
    p.ok_mask = 0;
    p.ok_timed = timed;
    p.ok_until = UINT64_MAX;
    for (uint32_t u = 0; u < 8; ++u) {
      if (p.verified_timed[u] != timed) continue;
      p.ok_mask |= uint8_t(1u << u);
      p.ok_until = std::min(p.ok_until, p.verified_until[u]);
    }
  }

  uint64_t run_voxel_unit(uint32_t w, uint64_t start) {
    const WorkUnit& u = s_.units[w];
    const uint32_t P = s_.pipelines;
    const uint64_t L = (u.samples + P - 1) / P;
    ++epoch_;
    uint32_t active = 0;
    for (uint32_t k = 0; k < P; ++k) {
      Pipe& p = pipes_[k];
      const uint64_t first = k * L;
      p.left = p.todo = first < u.samples ? std::min(L, u.samples - first) : 0;
      p.contention = 0;
      p.samples = 0;
      p.last_done = start;
      p.in_progress = false;
      p.gen_valid = 0;  // the generator's copy of the cache test starts afresh (epoch_)
      p.blk_pos = p.blk_len = 0;
      if (p.left) {
        seek(p, u, first);
        ++active;
      }
    }
    Frozen fz;
    uint64_t c = start;
    const bool contended = P > 1 && s_.ports < P;
    while (active > 0) {
      if constexpr (kFast) {
        // A blocking cache freezes the renderer in write intervals (MODEL.md §6): quiet cycles end
        // before the next one (no fill is timed during them, so the intervals stay as they are).
        const uint64_t writes = s_.blocking ? mem_.next_write_start(c) : UINT64_MAX;
        if (active == P && (P == 1 || P == 2) && writes > c) {
          c += P == 1 ? quiet_cycles<1>(c, contended, writes - c) : quiet_cycles<2>(c, contended, writes - c);
          active = 0;
          for (uint32_t k = 0; k < P; ++k) active += pipes_[k].todo > 0;
          if (active == 0) break;
        }
      }
      for (uint32_t k = 0; k < P; ++k) {
        Pipe& p = pipes_[k];
        if (p.todo == 0 || p.in_progress) continue;
        skip_write_block(c, fz);
        if constexpr (kFast) take_generated(p, w, c, fz);
        else take(p, w, c, fz);
      }
      skip_write_block(c, fz);
      if (contended) arbitrate(c);
      for (uint32_t k = 0; k < P; ++k) {
        Pipe& p = pipes_[k];
        if (!p.in_progress) continue;
        if (!contended) p.rem = 0;  // enough ports for everyone: every read is granted
        if (p.rem == 0) {
          complete(p, c, u.slice);
          if (p.todo == 0) --active;
        } else {
          ++p.contention;
        }
      }
      ++c;
    }
    uint32_t crit = 0;
    for (uint32_t k = 1; k < P; ++k)
      if (pipes_[k].last_done > pipes_[crit].last_done) crit = k;
    const uint64_t T = pipes_[crit].last_done - start + 1;
    const uint64_t stalls = fz.demand_miss + fz.bank_wait + fz.bandwidth + fz.write_block + pipes_[crit].contention;
    assert(T == pipes_[crit].samples + stalls);
    (void)stalls;
    add_unit(u, T, fz, pipes_[crit].contention, L);
    return start + T;
  }

  // From cycle c, the cycles in which every pipeline takes a generated sample that needs no
  // memory-system action (its reads are cached or resolved earlier in the work unit) and no slot
  // check, and no two pipelines miss at the same unit (when ports are contended): each sample
  // completes in its own cycle and nothing else happens (MODEL.md §2, §3), so they are counted in
  // bulk, at most max_cycles. Returns how many; 0 if the next cycle needs the full treatment. The
  // cache work of the sample it stops at may already be done; take_generated() repeats it, to the
  // same effect.
  template <uint32_t NP>
  uint64_t quiet_cycles(uint64_t c, bool contended, uint64_t max_cycles) {
    const uint64_t timed = mem_.timed_count();
    Pipe* pp[NP];
    uint64_t n = max_cycles;
    for (uint32_t k = 0; k < NP; ++k) {
      Pipe& p = pipes_[k];
      if (p.in_progress || p.todo == 0) return 0;
      if (p.blk_pos == p.blk_len) generate(p);
      n = std::min<uint64_t>(n, p.blk_len - p.blk_pos);
      pp[k] = &p;
    }
    uint8_t ok[NP];
    uint64_t limit = UINT64_MAX;  // cycles from c + limit on need a slot check
    auto refresh = [&](uint32_t k, uint64_t i) {
      const Pipe& p = *pp[k];
      ok[k] = p.ok_timed == timed && c + i < p.ok_until ? p.ok_mask : 0;
      if (ok[k]) limit = std::min(limit, p.ok_until - c);
    };
    for (uint32_t k = 0; k < NP; ++k) refresh(k, 0);
    const uint8_t clash = NP > 1 && contended ? 0xFF : 0;
    uint64_t i = 0;
    for (; i < n && i < limit; ++i) {
      // The common stretch first, a branch per cycle: no action, no check, no clash.
      const uint64_t end = std::min(n, limit);
      if constexpr (NP == 1) {
        const Generated* g0 = pp[0]->block + pp[0]->blk_pos;
        while (i < end && !(g0[i].action | (g0[i].miss & ~ok[0]))) ++i;
      } else {
        const Generated *g0 = pp[0]->block + pp[0]->blk_pos, *g1 = pp[1]->block + pp[1]->blk_pos;
        const uint8_t ok0 = ok[0], ok1 = ok[1];
        while (i < end && !(g0[i].action | g1[i].action | (g0[i].miss & ~ok0) | (g1[i].miss & ~ok1) |
                            (g0[i].miss & g1[i].miss & clash)))
          ++i;
      }
      if (i == end) break;
      uint8_t any = 0;
      for (uint32_t k = 0; k < NP; ++k) {
        const Generated& g = pp[k]->block[pp[k]->blk_pos + i];
        if (g.action) {
          if (!known_action(*pp[k], g)) goto stop;
          refresh(k, i);
        }
        if (g.miss & ~ok[k]) goto stop;
        if (g.miss & any) goto stop;
        any |= g.miss & clash;
      }
    }
  stop:
    if (i == 0) return 0;
    for (Pipe* p : pp) {
      p->blk_pos += uint32_t(i);
      p->todo -= i;
      p->samples += i;
      p->last_done = c + i - 1;
    }
    return i;
  }

  // A generated sample's cache work when it needs nothing from the memory system; false if it does.
  bool known_action(Pipe& p, const Generated& g) {
    if (g.action == kMerge) {
      merge_from_siblings(p, g.units, g.merge_xor);
      return true;
    }
    load_base(p, uint32_t(&g - p.block));
    p.miss = g.miss;
    uint64_t pending[8];
    return known_reads(p, g.units, pending) == 0;
  }

  void arbitrate(uint64_t c) {
    const uint32_t P = s_.pipelines;
    // rotating priority: pipeline (c mod P) first (no division on the common P = 2 path)
    const uint32_t first = P == 2 ? uint32_t(c & 1) : uint32_t(c % P);
    if (s_.ports == 1) {
      uint8_t taken = 0;
      for (uint32_t i = 0, k = first; i < P; ++i, k = k + 1 == P ? 0 : k + 1) {
        Pipe& p = pipes_[k];
        if (!p.in_progress) continue;
        const uint8_t g = p.rem & uint8_t(~taken);
        p.rem &= uint8_t(~g);
        taken |= g;
      }
      return;
    }
    uint32_t used[8] = {};
    for (uint32_t i = 0, k = first; i < P; ++i, k = k + 1 == P ? 0 : k + 1) {
      Pipe& p = pipes_[k];
      if (!p.in_progress) continue;
      for (uint32_t u = 0; u < 8; ++u)
        if ((p.rem >> u & 1) && used[u] < s_.ports) {
          ++used[u];
          p.rem &= uint8_t(~(1u << u));
        }
    }
  }

  // ---- sub-cube level (MODEL.md §8, §9.8) ----
  struct Event {
    uint64_t step;
    uint32_t chunk;
    uint64_t id;
  };
  uint64_t work_cycles(uint64_t c, uint64_t cycles, Frozen& fz) {  // `cycles` working cycles from c
    if (!s_.blocking) return c + cycles;
    while (cycles > 0) {
      skip_write_block(c, fz);
      const uint64_t next = mem_.next_write_start(c);
      const uint64_t run = next == UINT64_MAX ? cycles : std::min(cycles, next - c);
      if (run == 0) continue;
      c += run;
      cycles -= run;
    }
    return c;
  }

  uint64_t run_subcube_unit(uint32_t w, uint64_t start) {
    const WorkUnit& u = s_.units[w];
    const FrameTrace& f = *s_.frame;
    const uint32_t P = s_.pipelines;
    const uint64_t L = (u.samples + P - 1) / P;
    const uint64_t chunks = (u.samples + L - 1) / L;
    const uint64_t last_len = u.samples - (chunks - 1) * L;
    events_.clear();
    uint64_t ord = 0;
    for (uint32_t r = u.row_begin; r < u.row_end; ++r) {
      const RowRecord& row = f.rows[r];
      for (uint32_t t = row.touch_begin; t < row.touch_begin + row.touch_count; ++t) {
        const uint64_t o = ord + f.touches[t].ordinal;
        events_.push_back({o % L, uint32_t(o / L), f.touches[t].id});
      }
      ord += row.sample_count;
    }
    std::sort(events_.begin(), events_.end(),
              [](const Event& a, const Event& b) { return a.step != b.step ? a.step < b.step : a.chunk < b.chunk; });
    auto cost = [&](uint64_t j) {
      const uint64_t act = j < last_len ? chunks : chunks - 1;
      return (act + s_.ports - 1) / s_.ports;
    };
    auto steps_cycles = [&](uint64_t j0, uint64_t j1) {  // total cycles of steps [j0, j1)
      const uint64_t full_hi = std::min(j1, last_len);
      uint64_t total = 0;
      if (full_hi > j0) total += (full_hi - j0) * cost(j0);
      const uint64_t lo = std::max(j0, last_len);
      if (j1 > lo) total += (j1 - lo) * cost(lo);
      return total;
    };
    Frozen fz;
    uint64_t c = start, j = 0;
    for (size_t e = 0; e < events_.size();) {
      const uint64_t step = events_[e].step;
      c = work_cycles(c, steps_cycles(j, step), fz);
      j = step;
      skip_write_block(c, fz);
      size_t e1 = e;
      while (e1 < events_.size() && events_[e1].step == step) ++e1;
      for (; e < e1; ++e) {
        Assignment a;
        resolve(&events_[e].id, 1, w, c, &a, fz);
        check_read(events_[e].id, mem_.slot_index(a), c, u.slice);
      }
    }
    c = work_cycles(c, steps_cycles(j, L), fz);
    const uint64_t T = c - start;
    const uint64_t contention = steps_cycles(0, L) - L;
    add_unit(u, T, fz, contention, L);
    return c;
  }

  // ---- statistics ----
  void add_unit(const WorkUnit& u, uint64_t T, const Frozen& fz, uint64_t contention, uint64_t ideal) {
    cycles_ += T;
    ideal_ += ideal;
    samples_ += u.samples;
    st_.demand_miss += fz.demand_miss;
    st_.bank_wait += fz.bank_wait;
    st_.bandwidth += fz.bandwidth;
    st_.write_block += fz.write_block;
    st_.port_contention += contention;
    if (s_.profile) add_unit_profile(u, T, fz, contention, ideal);
  }

  // Per work unit, never per sample (MODEL.md §3 "Per-work-unit profile"): the unit's fills and
  // rotations are those since the previous unit's end, so the entries sum to the frame's totals.
  void add_unit_profile(const WorkUnit& u, uint64_t T, const Frozen& fz, uint64_t contention, uint64_t ideal) {
    pb::FrameProfile* fp = result_.stats.mutable_profile();
    pb::WorkUnitProfile* e = fp->add_units();
    e->set_unit(uint32_t(fp->units_size() - 1));
    e->set_slice(u.slice);
    e->set_segment(u.segment);  // cleared by run_replay when work units are whole slices
    e->set_samples(u.samples);
    e->set_cycles(T);
    e->set_ideal_cycles(ideal);
    pb::StallCycles* sc = e->mutable_stall_cycles();
    sc->set_demand_miss(fz.demand_miss);
    sc->set_bank_wait(fz.bank_wait);
    sc->set_write_block(fz.write_block);
    sc->set_bandwidth(fz.bandwidth);
    sc->set_port_contention(contention);
    e->set_subcube_fills(mem_.fill_count() - profile_fills_);
    e->set_bank_rotations(mem_.rotations - profile_rotations_);
    profile_fills_ = mem_.fill_count();
    profile_rotations_ = mem_.rotations;
  }

  void finish_stats(uint64_t) {
    pb::FrameStats& s = result_.stats;
    s.set_frame(s_.frame->info.frame());
    s.set_samples(samples_);
    s.set_cycles(cycles_);
    pb::StallCycles* sc = s.mutable_stall_cycles();
    sc->set_demand_miss(st_.demand_miss);
    sc->set_bank_wait(st_.bank_wait);
    sc->set_write_block(st_.write_block);
    sc->set_bandwidth(st_.bandwidth);
    sc->set_port_contention(st_.port_contention);
    const double seconds = double(cycles_) / (s_.clock_mhz * 1e6);
    s.set_frame_seconds(seconds);
    s.set_fps(seconds > 0 ? 1.0 / seconds : 0);
    s.set_hazards(hazards_);
    s.set_subcube_fills(mem_.fill_count());
    s.set_rdram_bytes(mem_.fill_count() * s_.fill_bytes_all_units);
    s.set_bank_rotations(mem_.rotations);
    s.set_ideal_cycles(ideal_);
    s.set_subcubes_touched(touched_);
    uint64_t reads = 0;
    for (uint64_t r : unit_reads_) reads += r;
    s.set_main_cache_reads(reads);
    s.set_post_cache_hits(8 * samples_ - reads);
    s.set_max_unit_reads(*std::max_element(unit_reads_, unit_reads_ + 8));
    result_.mapper_bytes = mem_.mapper.memory_bytes();
  }

  // Sub-cubes resolved in the current work unit (prefetch mode), a direct-mapped table shared by
  // the pipelines: a unit that moves into a sub-cube a neighbouring unit, row or pipeline already
  // read in this work unit copies its assignment and slot check instead of resolving it again.
  struct Resolved {
    uint64_t id = kNoSubcube;
    uint32_t epoch = 0, gen = 0, slot = 0;
    uint64_t verified_timed = ~uint64_t{0}, verified_until = 0;
  };
  static constexpr int kRecentBits = 11;
  static size_t recent_index(uint64_t id) { return size_t((id * 0x9E3779B97F4A7C15ull) >> (64 - kRecentBits)); }
  std::vector<Resolved> recent_ = std::vector<Resolved>(size_t{1} << kRecentBits);

  const FrameSetup& s_;
  MemorySystem<MapperT> mem_;
  std::vector<uint64_t> sc_[3];
  std::vector<uint32_t> off_[3];
  std::vector<uint64_t> key_[3];
  uint32_t n3_ = 0;
  uint32_t subcube_shift_ = 0;         // log2 n if n is a power of two, else 0
  std::vector<uint32_t> subcube_of_;   // b -> b / n (n not a power of two)
  bool narrow_ = false;                // every fixed-point position fits 31 bits (generate_single)
  uint16_t scratch_bits_[kBlock];      // generate_single's per-axis passes
  std::vector<Pipe> pipes_;
  std::vector<uint64_t> need_;
  uint32_t prefetched_ = 0;  // bank-space lead: work units [0, prefetched_) processed
  std::vector<Event> events_;
  std::vector<uint16_t> slot_data_, box_;
  std::optional<render::Compositor> comp_;
  uint32_t epoch_ = 0;
  FrameResult result_;
  struct {
    uint64_t demand_miss = 0, bank_wait = 0, bandwidth = 0, write_block = 0, port_contention = 0;
  } st_;
  uint64_t cycles_ = 0, ideal_ = 0, samples_ = 0, hazards_ = 0, touched_ = 0;
  uint64_t unit_reads_[8] = {};  // main-cache reads per memory unit
  uint64_t profile_fills_ = 0, profile_rotations_ = 0;  // --profile: counts at the previous unit's end

  // Per-unit read counting without a memory increment per sample: a miss mask spread to one
  // 16-bit lane per unit (units 0-3 and 4-7), summed in registers and flushed per generated block.
  static constexpr auto kSpread = [] {
    std::array<std::array<uint64_t, 256>, 2> t{};
    for (uint32_t m = 0; m < 256; ++m)
      for (uint32_t u = 0; u < 8; ++u)
        if (m >> u & 1) t[u >> 2][m] |= uint64_t{1} << (16 * (u & 3));
    return t;
  }();
  void add_unit_reads(uint64_t lo, uint64_t hi) {
    for (uint32_t u = 0; u < 4; ++u) {
      unit_reads_[u] += (lo >> (16 * u)) & 0xFFFF;
      unit_reads_[4 + u] += (hi >> (16 * u)) & 0xFFFF;
    }
  }
};

}  // namespace volmem::replay
