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

#include "ahead_generator.h"
#include "image.h"
#include "memory_system.h"
#include "models.h"
#include "render_core.h"
#include "report.pb.h"
#include "sample_generator.h"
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
  // Timing level: a second thread generates the pipelines' samples ahead of the cycle loop
  // (MODEL.md §10.2); same report either way.
  bool generate_ahead = false;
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
  // Timing level: each pipeline's samples come generated ahead (sample_generator.h, MODEL.md §10):
  // which units miss their post-cache and whether any missing unit's sub-cube changed depend only on
  // the pipeline's own sample sequence, never on time, so the cycle loop sees a precomputed mask per
  // sample and runs the sub-cube resolution only when a unit crossed into another sub-cube. Data mode
  // takes the plain per-sample path (post-cache values depend on time through hazards); tests hold
  // the two to the same cycles and stalls.
  static constexpr bool kFast = !kData;
  using Inline = InlineStream<PostCacheT, kSingle>;
  using Ahead = AheadStreams<PostCacheT, kSingle>;

 public:
  explicit FrameEngine(const FrameSetup& s)
      : s_(s), mem_(s.mem, s.grid.subcube_count(), s.rdram), t_(s.grid) {
    pipes_.resize(s.pipelines);
    for (uint32_t k = 0; k < s.pipelines; ++k) {
      pipes_[k].index = k;
      if constexpr (kData)
        for (auto& pc : pipes_[k].pc) pc = PostCacheT(std::max<uint32_t>(1, s.post_entries));
    }
  }

  FrameResult run_voxel() {
    if constexpr (kData) comp_.emplace(*s_.render);
    if constexpr (kFast) {
      const bool prefetch = s_.prefetcher != nullptr;
      if (s_.generate_ahead) {
        ahead_ = std::make_unique<Ahead>(*s_.frame, t_, s_.units, s_.pipelines, s_.prefetcher, s_.post_entries);
      } else {
        inline_.reserve(s_.pipelines);
        for (uint32_t k = 0; k < s_.pipelines; ++k) inline_.emplace_back(*s_.frame, t_, prefetch, s_.post_entries);
      }
    }
    uint64_t t = 0;
    for (uint32_t w = 0; w < s_.units.size(); ++w) {
      prefetch_at_unit_start(w, t);
      t = run_voxel_unit(w, t);
    }
    if constexpr (kFast) {
      if (ahead_) ahead_->add_reads(&reads_);
      for (const Inline& g : inline_) g.add_reads(&reads_);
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
  // One pipeline's state in the cycle loop.
  struct Pipe {
    uint32_t index = 0;
    uint64_t todo = 0;  // samples of the chunk not yet completed
    // sample in progress: its post-cache misses and the reads not yet granted a port
    bool in_progress = false;
    uint8_t miss = 0, rem = 0;
    uint32_t bx = 0, by = 0, bz = 0;  // its base voxel
    // resolved sub-cube per unit (valid for one work unit: epoch)
    uint64_t read_id[8] = {};
    uint64_t cached_id[8] = {};
    uint32_t cached_slot[8] = {}, cached_gen[8] = {}, cached_epoch[8] = {};
    // slot checks: unit u's check holds while no fill is timed (verified_timed) and before
    // verified_until. Summary: every unit in ok_mask was verified at timed count ok_timed and stays
    // verified before cycle ok_until, so a sample missing only those units needs no slot check.
    uint64_t verified_timed[8] = {}, verified_until[8] = {};
    uint8_t ok_mask = 0;
    uint64_t ok_timed = 0, ok_until = 0;
    // per work unit
    uint64_t contention = 0, last_done = 0, samples = 0;
    // timing level: the generated block being consumed (sample_generator.h)
    const GeneratedBlock* blk = nullptr;
    uint32_t blk_pos = 0, blk_len = 0;
    // data level (plain path): the cursor, the post-caches and the values the units delivered
    SampleCursor cur;
    bool have_last = false;
    uint32_t cand[3][2] = {{~0u, ~0u}, {~0u, ~0u}, {~0u, ~0u}};  // single-entry post-caches
    uint64_t key[8] = {};
    uint32_t read_off[8] = {};
    uint16_t uval[8] = {};
    PostCacheT pc[8];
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
      if (ahead_) ahead_->need(u, &need_);  // possibly computed ahead on the generator thread
      else s_.prefetcher->need(*s_.frame, s_.units[u], &need_);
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
    if (slot_data_.size() < (size_t(slot) + 1) * t_.n3)  // grows with the slots actually used
      slot_data_.resize(std::max(slot_data_.size() * 2, (size_t(slot) + 1) * t_.n3));
    uint16_t* buf = &slot_data_[size_t(slot) * t_.n3];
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
    std::fill(buf, buf + t_.n3, uint16_t(0));
    for (uint32_t z = 0; z < sz; ++z)
      for (uint32_t y = 0; y < sy; ++y)
        for (uint32_t x = 0; x < sx; ++x) buf[x + n * (y + n * z)] = box_[x + sx * (y + size_t(sy) * z)];
  }

  // ---- voxel level ----
  // Data level (plain path): which of the 8 units miss their post-cache for the sample with base
  // (bx, by, bz) (MODEL.md §2, §9.1), with the values of those that hit; the misses are inserted when
  // the sample completes. The timing level's generator does the same ahead (sample_generator.h).
  uint8_t post_cache_misses(Pipe& p, uint32_t bx, uint32_t by, uint32_t bz) {
    if (p.have_last && bx == p.bx && by == p.by && bz == p.bz && s_.post_entries > 0)
      return 0;  // same base: every unit's voxel is its post-cache's newest entry
    p.bx = bx;
    p.by = by;
    p.bz = bz;
    const uint32_t cand[3][2] = {{(bx + 1) & ~1u, bx | 1u}, {(by + 1) & ~1u, by | 1u}, {(bz + 1) & ~1u, bz | 1u}};
    uint8_t miss = 0;
    if constexpr (kSingle) {
      miss = p.have_last ? single_entry_misses(cand, p.cand) : uint8_t(0xFF);
      for (int a = 0; a < 3; ++a) p.cand[a][0] = cand[a][0], p.cand[a][1] = cand[a][1];
    } else {
      const uint64_t kx[2] = {cand[0][0], cand[0][1]}, ky[2] = {t_.key[1][cand[1][0]], t_.key[1][cand[1][1]]},
                     kz[2] = {t_.key[2][cand[2][0]], t_.key[2][cand[2][1]]};
      for (uint32_t u = 0; u < 8; ++u) {
        const uint64_t key = kx[u & 1] + ky[(u >> 1) & 1] + kz[u >> 2];
        p.key[u] = key;
        uint16_t v;
        if (s_.post_entries > 0 && p.pc[u].lookup(key, &v)) {
          p.uval[u] = v;
          continue;
        }
        miss |= uint8_t(1u << u);
      }
    }
    p.have_last = true;
    return miss;
  }

  // Plain path: a sample is about to be processed: find its post-cache misses and resolve them.
  void take(Pipe& p, uint32_t w, uint64_t& c, Frozen& fz) {
    p.in_progress = true;
    p.miss = p.rem = post_cache_misses(p, uint32_t(p.cur.x >> kFracBits), uint32_t(p.cur.y >> kFracBits),
                                       uint32_t(p.cur.z >> kFracBits));
    if (p.miss) resolve_reads(p, p.miss, w, c, fz);
  }

  // Fast path: the pipeline's next generated block (the previous one is fully consumed).
  void refill(Pipe& p) {
    p.blk = ahead_ ? ahead_->next(p.index) : inline_[p.index].next();
    p.blk_pos = 0;
    p.blk_len = p.blk->len;
  }

  // Fast path: the next generated sample; resolution only if a missing unit changed sub-cube.
  void take_generated(Pipe& p, uint32_t w, uint64_t& c, Frozen& fz) {
    if (p.blk_pos == p.blk_len) refill(p);
    const uint32_t at = p.blk_pos++;
    const Generated& g = p.blk->g[at];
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
    p.bx = p.blk->base[0][at];
    p.by = p.blk->base[1][at];
    p.bz = p.blk->base[2][at];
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
    const UnitSubcubes sc = unit_subcubes(t_, p.bx, p.by, p.bz);
    int npending = 0;
    for (uint32_t m = units; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m));
      const uint64_t id = sc.id(u);
      p.read_id[u] = id;
      if constexpr (kData) {
        const uint32_t cx[2] = {(p.bx + 1) & ~1u, p.bx | 1u}, cy[2] = {(p.by + 1) & ~1u, p.by | 1u},
                       cz[2] = {(p.bz + 1) & ~1u, p.bz | 1u};
        p.read_off[u] = t_.off[0][cx[u & 1]] + t_.off[1][cy[(u >> 1) & 1]] + t_.off[2][cz[u >> 2]];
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
      reads_.add(UnitReadCounter::kSpread[0][miss], UnitReadCounter::kSpread[1][miss]);  // the fast path counts when it generates
      const RowRecord& row = s_.frame->rows[p.cur.row];
      const uint32_t bp = (p.bx & 1) | (p.by & 1) << 1 | (p.bz & 1) << 2;
      uint16_t vox[8];
      for (uint32_t u = 0; u < 8; ++u) vox[u ^ bp] = p.uval[u];
      comp_->begin_row(row.slice, row.v);
      comp_->add_sample(vox, p.cur.x, p.cur.y, p.cur.z, p.cur.col);
    }
    p.in_progress = false;
    p.last_done = c;
    ++p.samples;
    --p.todo;
    if constexpr (!kFast) p.cur.skip(*s_.frame, 1);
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
      p.todo = first < u.samples ? std::min(L, u.samples - first) : 0;
      p.contention = 0;
      p.samples = 0;
      p.last_done = start;
      p.in_progress = false;
      assert(p.blk_pos == p.blk_len);  // the previous chunk was consumed to its end
      if constexpr (kFast) {
        if (!ahead_) inline_[k].start_unit(u, first, p.todo);
      } else if (p.todo) {
        p.cur.left = p.todo;
        p.cur.seek(*s_.frame, u, first);
      }
      active += p.todo > 0;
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
      if (p.blk_pos == p.blk_len) refill(p);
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
        const Generated* g0 = pp[0]->blk->g + pp[0]->blk_pos;
        while (i < end && !(g0[i].action | (g0[i].miss & ~ok[0]))) ++i;
      } else {
        const Generated *g0 = pp[0]->blk->g + pp[0]->blk_pos, *g1 = pp[1]->blk->g + pp[1]->blk_pos;
        const uint8_t ok0 = ok[0], ok1 = ok[1];
        while (i < end && !(g0[i].action | g1[i].action | (g0[i].miss & ~ok0) | (g1[i].miss & ~ok1) |
                            (g0[i].miss & g1[i].miss & clash)))
          ++i;
      }
      if (i == end) break;
      uint8_t any = 0;
      for (uint32_t k = 0; k < NP; ++k) {
        const Generated& g = pp[k]->blk->g[pp[k]->blk_pos + i];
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
    load_base(p, uint32_t(&g - p.blk->g));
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
    for (uint64_t r : reads_.reads) reads += r;
    s.set_main_cache_reads(reads);
    s.set_post_cache_hits(8 * samples_ - reads);
    s.set_max_unit_reads(*std::max_element(reads_.reads, reads_.reads + 8));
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
  const GridTables t_;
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
  UnitReadCounter reads_;  // main-cache reads per memory unit (fast path: the generators' too)
  std::vector<Inline> inline_;    // timing level, one thread: each pipeline's generator
  std::unique_ptr<Ahead> ahead_;  // timing level, generate_ahead: the generator thread
  uint64_t profile_fills_ = 0, profile_rotations_ = 0;  // --profile: counts at the previous unit's end
};

}  // namespace volmem::replay
