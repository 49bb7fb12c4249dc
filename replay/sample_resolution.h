// Resolution (MODEL.md §5, §7, §9.2-§9.5): turning a sample's reads of its post-cache misses into
// sub-cube assignments against the cache state (mapper, demand fetch, rotation), and the slot checks
// that count hazards. Shared by the voxel level's plain and fast paths and by the sub-cube level;
// the fast path's shortcuts (§10 fact 3: a sub-cube resolved once in a work unit keeps its
// assignment) live here too, in known_reads(), because they are exact only next to the full rule.
#pragma once
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <memory>
#include <vector>

#include "memory_system.h"
#include "models.h"
#include "pipe_state.h"
#include "report.pb.h"
#include "sample_generator.h"

namespace volmem::replay {

// Stall cycles a work unit froze, by cause (MODEL.md §3).
struct Frozen {
  uint64_t demand_miss = 0, bank_wait = 0, bandwidth = 0, write_block = 0;
};

inline constexpr size_t kHazardLog = 16;

// SetupT is FrameSetup (engine_frame.h), a template parameter so this header needs only its fields.
template <Mapper MapperT, class SetupT>
class SampleResolution {
 public:
  SampleResolution(const SetupT& s, MemorySystem<MapperT>& mem, const GridTables& t) : s_(s), mem_(mem), t_(t) {}
  SampleResolution(const SampleResolution&) = delete;  // recent_ and UnitReads point into it
  SampleResolution& operator=(const SampleResolution&) = delete;

  // A new work unit: every per-unit cached resolution (UnitReads, the recent table) expires, and the
  // records of the last one are reused (start_pipe() has let go of them).
  void start_work_unit() {
    ++epoch_;
    ++stamp_;
    pool_used_ = 0;
    pool_next_ = pool_end_ = nullptr;
  }
  // A pipeline's reads at the start of a work unit: no unit holds a resolution of it yet.
  void start_pipe(UnitReads& r) {
    for (UnitRead*& p : r.rec) p = &null_;
    r.memo_stamp = 0;
  }
  uint32_t epoch() const { return epoch_; }
  uint64_t hazards() const { return hazards_; }
  uint64_t touched() const { return touched_; }
  std::vector<pb::HazardEvent> take_hazard_log() { return std::move(hazard_log_); }

  // Resolves the sub-cubes `ids` (distinct, sorted) a sample reads in work unit w: demand fetch and
  // rotation. Writes the assignment of each into out[]. May advance c (global freeze).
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

  // Slot check (§9.4): a read of `id` from `slot` in cycle c; a hazard if the slot holds another.
  void check_read(uint64_t id, uint32_t slot, uint64_t c, uint32_t slice) {
    const uint64_t held = mem_.content(slot, c);
    if (held == id) return;
    ++hazards_;
    if (hazard_log_.size() < kHazardLog) {
      pb::HazardEvent h;
      h.set_frame(s_.frame->info.frame());
      h.set_slice(slice);
      h.set_subcube(id);
      h.set_bank(mem_.bank_of(slot));
      h.set_slot(mem_.slot_of(slot));
      h.set_found(held == kNoSubcube ? UINT64_MAX : held);
      hazard_log_.push_back(h);
    }
  }

  // Resolves the sub-cubes of the sample's post-cache misses `units` (at base s.bx/by/bz) that are
  // not cached for their unit in this work unit: demand fetch, rotation (MODEL.md §5, §7, §9.3).
  void resolve_reads(const SampleInFlight& s, UnitReads& r, uint8_t units, uint32_t w, uint64_t& c, Frozen& fz) {
    uint64_t pending[8];
    const int npending = known_reads(s, r, units, pending);
    if (npending == 0) return;
    std::sort(pending, pending + npending);
    Assignment a[8];
    resolve(pending, npending, w, c, a, fz);
    uint8_t resolved = 0;
    if (s_.prefetcher) {  // one shared record per sub-cube, found again through the recent table
      UnitRead* done[8];
      ++stamp_;  // the recent table changes: known_reads() may answer otherwise
      r.memo_stamp = 0;
      for (int i = 0; i < npending; ++i) {
        done[i] = new_record();
        *done[i] = {pending[i], epoch_, a[i].gen, mem_.slot_index(a[i]), ~uint64_t{0}, 0};
        recent_[recent_index(pending[i])] = done[i];
      }
      for (uint32_t m = r.read_pending; m; m &= m - 1) {
        const uint32_t u = uint32_t(std::countr_zero(m));
        for (int i = 0; i < npending; ++i)
          if (pending[i] == r.read_id[u]) r.rec[u] = done[i], resolved |= uint8_t(1u << u);
      }
    } else {  // each unit its own
      for (uint32_t m = r.read_pending; m; m &= m - 1) {
        const uint32_t u = uint32_t(std::countr_zero(m));
        for (int i = 0; i < npending; ++i) {
          if (pending[i] != r.read_id[u]) continue;
          r.own[u] = {pending[i], epoch_, a[i].gen, mem_.slot_index(a[i]), ~uint64_t{0}, 0};
          r.rec[u] = &r.own[u];
          resolved |= uint8_t(1u << u);
        }
      }
    }
    r.ok_mask &= uint8_t(~resolved);
  }

  // The part of resolve_reads() that needs no memory-system action: reads served by the unit's
  // cached sub-cube or by one resolved earlier in this work unit. Puts the distinct rest in
  // pending[] and returns how many; idempotent, so it may run again on the same sample.
  // `units`: the missing units to look at (the others are known to hit their cached sub-cube).
  [[gnu::always_inline]] int known_reads(const SampleInFlight& s, UnitReads& r, uint8_t units, uint64_t* pending) {
    if (!s_.prefetcher) return known_reads_own(unit_subcubes(t_, s.bx, s.by, s.bz), r, units, pending);
    if (r.memo_stamp == stamp_ && s.bx == r.memo_base[0] && s.by == r.memo_base[1] && s.bz == r.memo_base[2] &&
        units == r.memo_units) {  // asked again, nothing changed since: the same answer
      for (int i = 0; i < r.memo_n; ++i) pending[i] = r.memo_pending[i];
      return r.memo_n;
    }
    const UnitSubcubes sc = unit_subcubes(t_, s.bx, s.by, s.bz);
    // With a prefetcher, a sub-cube resolved once in this work unit keeps its assignment for the
    // rest of it (the prefetcher runs only at unit starts, a demand fill happens only to an
    // unassigned sub-cube) and needs no rotation again: reuse its record, with its slot check. The
    // units are taken a sub-cube at a time: units that differ only on axes whose two candidates lie
    // in one sub-cube read the same one (and units of different groups read different ones), and
    // any record of that sub-cube in this work unit is as good as another.
    const uint32_t epoch = epoch_;
    const uint32_t one = uint32_t(sc.ix[0] == sc.ix[1]) | uint32_t(sc.iy[0] == sc.iy[1]) << 1 |
                         uint32_t(sc.iz[0] == sc.iz[1]) << 2;  // axes within one sub-cube
    // the summary in locals (stores through r.rec may alias it), written back at the end
    uint8_t ok_mask = r.ok_mask, pend = 0;
    const uint64_t ok_timed = r.ok_timed;
    uint64_t ok_until = r.ok_until;
    int npending = 0;
    for (uint32_t m = units; m;) {
      const uint32_t u = uint32_t(std::countr_zero(m));
      const uint8_t group = uint8_t(kSameSubcube[one][u] & m);
      m &= ~uint32_t(group);
      const uint64_t id = sc.id(u);
      UnitRead* e = r.rec[u];
      if (e->id != id || e->epoch != epoch) {
        e = recent_[recent_index(id)];
        if (e->id != id || e->epoch != epoch) {
          for (uint32_t g = group; g; g &= g - 1) r.read_id[std::countr_zero(g)] = id;
          pend |= group;
          pending[npending++] = id;  // distinct: one per group
          continue;
        }
      }
      for (uint32_t g = group; g; g &= g - 1) r.rec[std::countr_zero(g)] = e;
      if (e->verified_timed == ok_timed) {  // keeps the summary's invariant (verify_reads)
        ok_mask |= group;
        ok_until = std::min(ok_until, e->verified_until);
      } else {
        ok_mask &= uint8_t(~group);
      }
    }
    r.ok_mask = ok_mask;
    r.ok_until = ok_until;
    r.read_pending = pend;
    r.memo_stamp = npending ? stamp_ : 0;  // the memo holds only the last sample asked about
    if (npending) {
      r.memo_base[0] = s.bx, r.memo_base[1] = s.by, r.memo_base[2] = s.bz;
      r.memo_units = units;
      r.memo_n = npending;
      for (int i = 0; i < npending; ++i) r.memo_pending[i] = pending[i];
    }
    return npending;
  }

  // The units in `units` moved into the sub-cube their sibling (u ^ x) holds, resolved in this work
  // unit: resolve_reads() would find the sibling's assignment (stable within the unit, MODEL.md
  // §9.2) and no rotation to wait for, so copy it with the sibling's slot check.
  [[gnu::always_inline]] void merge_from_siblings(UnitReads& r, uint8_t units, uint8_t x) const {
    r.memo_stamp = 0;
    for (uint32_t m = units; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m)), v = u ^ x;
      r.rec[u] = r.rec[v];
    }
    // each moved unit takes its sibling's summary bit: siblings sit x below (odd side) or above
    const bool odd_side = (std::countr_zero(units) & x) != 0;
    const uint8_t from = odd_side ? uint8_t(r.ok_mask << x) : uint8_t(r.ok_mask >> x);
    r.ok_mask = uint8_t((r.ok_mask & ~units) | (from & units));
  }

  // The slot checks of a sample completing in cycle c with post-cache misses `miss`, unless the
  // summary says every one is still verified. Returns the missing units whose slot does not hold
  // the sub-cube they read (the sample's hazards; what the slot holds instead is
  // mem.slots[r.rec[u]->slot].current): data mode reads their voxels from that sub-cube.
  uint8_t check_reads(uint8_t miss, UnitReads& r, uint64_t c, uint32_t slice) {
    if (miss && ((miss & ~r.ok_mask) || r.ok_timed != mem_.timed_count() || c >= r.ok_until))
      return verify_reads(miss, r, c, slice);
    return 0;
  }

 private:
  // Slot checks of the sample's reads. A unit's check is cached until a new fill is timed or the
  // content it verified expires; ok_mask / ok_until summarise those caches for check_reads().
  uint8_t verify_reads(uint8_t miss, UnitReads& r, uint64_t c, uint32_t slice) {
    const uint64_t timed = mem_.timed_count();
    uint8_t wrong = 0;
    for (uint32_t m = miss; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m));
      UnitRead& cu = *r.rec[u];
      if (cu.verified_timed == timed && c < cu.verified_until) continue;
      check_read(cu.id, cu.slot, c, slice);
      const SlotState& st = mem_.slots[cu.slot];
      const bool holds = st.current == cu.id;
      wrong |= uint8_t(!holds) << u;
      cu.verified_timed = holds ? timed : ~uint64_t{0};
      cu.verified_until = !holds ? 0 : st.pending == kNoSubcube ? UINT64_MAX : st.pending_done;
    }
    uint8_t ok = 0;
    uint64_t until = UINT64_MAX;
    for (uint32_t u = 0; u < 8; ++u) {
      const UnitRead& cu = *r.rec[u];
      if (cu.verified_timed != timed) continue;
      ok |= uint8_t(1u << u);
      until = std::min(until, cu.verified_until);
    }
    r.ok_mask = ok;
    r.ok_timed = timed;
    r.ok_until = until;
    return wrong;
  }

  // known_reads() without a prefetcher: a unit's cached sub-cube serves it while valid (§7), the
  // others are pending.
  int known_reads_own(const UnitSubcubes& sc, UnitReads& r, uint8_t units, uint64_t* pending) {
    const uint32_t epoch = epoch_;
    uint8_t pend = 0;
    int npending = 0;
    for (uint32_t m = units; m; m &= m - 1) {
      const uint32_t u = uint32_t(std::countr_zero(m));
      const uint64_t id = sc.id(u);
      const UnitRead& cu = *r.rec[u];
      if (cu.id == id && cu.epoch == epoch && mem_.valid(Assignment{cu.gen, 0, 0})) continue;
      r.read_id[u] = id;
      pend |= uint8_t(1u << u);
      bool seen = false;
      for (int i = 0; i < npending; ++i) seen |= pending[i] == id;
      if (!seen) pending[npending++] = id;
    }
    r.read_pending = pend;
    return npending;
  }

  // kSameSubcube[one][u]: the units that read the sub-cube unit u reads when the axes in `one` (bit
  // a: axis a) have both candidates in one sub-cube, i.e. those that differ from u only on them.
  static constexpr auto kSameSubcube = [] {
    std::array<std::array<uint8_t, 8>, 8> t{};
    for (uint32_t one = 0; one < 8; ++one)
      for (uint32_t u = 0; u < 8; ++u)
        for (uint32_t v = 0; v < 8; ++v)
          if (((u ^ v) & ~one) == 0) t[one][u] |= uint8_t(1u << v);
    return t;
  }();

  // The pool of this work unit's resolved records (prefetch mode), in blocks that never move.
  UnitRead* new_record() {
    if (pool_next_ == pool_end_) [[unlikely]] {
      const size_t b = pool_used_ / kPoolBlock;
      if (b == pool_.size()) pool_.push_back(std::make_unique<UnitRead[]>(kPoolBlock));
      pool_next_ = pool_[b].get();
      pool_end_ = pool_next_ + kPoolBlock;
    }
    ++pool_used_;
    return pool_next_++;
  }
  static constexpr size_t kPoolBlock = 1024;
  // Sub-cubes resolved in the current work unit (prefetch mode), a direct-mapped table of records
  // shared by the pipelines: a unit that moves into a sub-cube a neighbouring unit, row or pipeline
  // already read in this work unit takes its record (assignment and slot check) instead of resolving
  // it again.
  static constexpr int kRecentBits = 11;
  static size_t recent_index(uint64_t id) { return size_t((id * 0x9E3779B97F4A7C15ull) >> (64 - kRecentBits)); }

  const SetupT& s_;
  MemorySystem<MapperT>& mem_;
  const GridTables& t_;
  UnitRead null_{kNoSubcube, 0, 0, 0, ~uint64_t{0}, 0};  // no resolution (epoch 0 is never current)
  std::vector<std::unique_ptr<UnitRead[]>> pool_;
  size_t pool_used_ = 0;  // records taken in this work unit (whole blocks before pool_next_'s)
  UnitRead *pool_next_ = nullptr, *pool_end_ = nullptr;
  std::vector<UnitRead*> recent_ = std::vector<UnitRead*>(size_t{1} << kRecentBits, &null_);
  uint32_t epoch_ = 0;
  uint64_t stamp_ = 1;  // changes whenever known_reads() may answer otherwise (UnitReads::memo_stamp)
  uint64_t hazards_ = 0, touched_ = 0;
  std::vector<pb::HazardEvent> hazard_log_;  // the first kHazardLog
};

}  // namespace volmem::replay
