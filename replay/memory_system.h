// The memory side of one frame's replay (MODEL.md §4-§7): generations and banks, the mapper, the
// prefetcher's bank assignment with the residency rule, the RDRAM channel's fill timing, slot
// contents (for hazards) and rotation. Shared by the voxel-level and sub-cube-level engines.
// Everything here runs per fill, per rotation or per sub-cube change, never per sample.
#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

#include "models.h"
#include "rdram_channel.h"

namespace volmem::replay {

inline constexpr uint64_t kNoSubcube = ~uint64_t{0};

struct Fill {
  uint64_t id = 0;
  uint32_t gen = 0, slot = 0;
  uint64_t processed = 0;  // time the prefetcher (or a demand) assigned it
  uint64_t eligible = 0, issue = 0, done = 0, ideal = 0;  // cycles (issue rounded down); done = stored
  uint64_t write_start = 0;  // blocking cache: the SRAM write occupies [write_start, done)
  Ticks bus_done = 0;        // its last byte leaves the channel (frees its internal bank)
};

// What one slot holds: `current`, plus at most one timed fill still in flight (MODEL.md §4: a slot
// holds the sub-cube of the last fill with done <= now).
struct SlotState {
  uint64_t current = kNoSubcube;
  uint64_t pending = kNoSubcube;
  uint64_t pending_done = 0;
  uint64_t loaded = kNoSubcube;  // data mode: whose voxels the slot's buffer holds
};

struct Wait {
  uint64_t end = 0;        // time the renderer resumes
  uint64_t bank_wait = 0;  // attribution of [start, end)
  uint64_t bandwidth = 0;
};

struct MemoryParams {
  uint32_t banks = 3;
  uint32_t slots = 1;       // C per bank
  bool prefetch = true;     // false: demand-filled cache (MODEL.md §7)
  ChannelTiming channel;     // RDRAM channel and SRAM store timing (rdram_channel.h)
  bool blocking = false;     // write intervals are queried (MODEL.md §6)
};

template <Mapper MapperT>
class MemorySystem {
 public:
  MemorySystem(const MemoryParams& p, uint64_t subcube_count, IRdram* rdram)
      : mapper(subcube_count), p_(p), R_(p.banks - 1), rdram_(rdram) {
    rdram_->reset();
    writable_time_.push_back(0);  // generation 0's bank is writable from time 0
  }

  MapperT mapper;

  // ---- assignment ----
  uint32_t next_fill_gen() const { return opened_ && (open_count_ >= p_.slots || open_closed_) ? open_gen_ + 1 : open_gen_; }
  bool valid(const Assignment& a) const { return !opened_ || a.gen + p_.banks > open_gen_; }
  // Slot-major numbering (slot * B + bank): the slot arrays grow only as far as slots are used, so
  // state stays proportional to the sub-cubes the scene touches even with huge banks.
  uint32_t slot_index(const Assignment& a) const { return a.slot * p_.banks + a.gen % p_.banks; }
  uint32_t bank_of(uint32_t index) const { return index % p_.banks; }
  uint32_t slot_of(uint32_t index) const { return index / p_.banks; }

  Assignment assign_fill(uint64_t id, uint32_t tag, uint64_t now) {
    if (!opened_) {
      opened_ = true;
    } else if (open_count_ >= p_.slots || open_closed_) {
      ++open_gen_;  // opening it invalidates generation open_gen_ - B: valid() sees that
      open_count_ = 0;
      open_closed_ = false;
    }
    Assignment a{open_gen_, open_count_++, tag};
    if (slots.size() <= slot_index(a)) slots.resize(std::max<size_t>(slot_index(a) + 1, slots.size() * 2));
    if (gen_last_fill_.size() <= a.gen) gen_last_fill_.resize(a.gen + 1, kNoFill);
    gen_last_fill_[a.gen] = fill_count();
    Fill f;
    f.id = id;
    f.gen = a.gen;
    f.slot = a.slot;
    f.processed = now;
    retire_fills();
    fills_.push_back(f);
    return a;
  }

  // Prefetcher processing of work unit `unit` at time `now` (MODEL.md §5 steps 2-3).
  void process(uint32_t unit, const std::vector<uint64_t>& need, uint64_t now) {
    if (need.empty()) return;
    bool any_new = false;
    uint32_t newest_resident = 0;
    // The listed sub-cubes with a valid assignment, counted by its generation: a valid generation lies
    // within the last B (open_gen_ - gen < B), so the residency test of any window M below is a pass
    // over B counters instead of over the list (the state does not change until the fills below).
    gen_count_.assign(p_.banks, 0);
    for (uint64_t id : need) {
      const MapperEntry* e = mapper.find(id);
      if (!e || e->count == 0 || !valid(e->newest)) {
        any_new = true;
      } else {
        newest_resident = std::max(newest_resident, e->newest.gen);
        ++gen_count_[open_gen_ - e->newest.gen];
      }
    }
    // The renderer's rotations only move forward: when w is rendered, every unit processed before it
    // has been rendered, so w reads no older window than theirs (newest_read_floor_).
    uint32_t M = std::max(any_new ? next_fill_gen() : newest_resident, newest_read_floor_);
    for (int guard = 0; guard < 1 << 20; ++guard) {
      uint64_t resident = 0;  // is_resident(e, M) over the list
      uint32_t max_gen = 0;
      for (uint32_t back = 0; back < p_.banks; ++back) {
        const uint32_t gen = open_gen_ - back;
        if (gen_count_[back] == 0 || uint64_t(gen) + R_ < uint64_t(M) + 1) continue;
        resident += gen_count_[back];
        max_gen = std::max(max_gen, gen);
      }
      const uint64_t fresh = need.size() - resident;
      uint32_t M2 = max_gen;
      if (fresh > 0) {
        const uint32_t g0 = next_fill_gen();
        const uint64_t room = (opened_ && g0 == open_gen_) ? p_.slots - open_count_ : p_.slots;
        M2 = g0 + uint32_t(fresh > room ? (fresh - room + p_.slots - 1) / p_.slots : 0);
      }
      M2 = std::max(M2, newest_read_floor_);
      if (M2 == M) break;
      M = M2;
    }
    newest_read_floor_ = M;
    for (uint64_t id : need) {
      if (is_resident(mapper.find(id), M)) continue;
      const Assignment a = assign_fill(id, unit, now);
      mapper.get(id).assign(a);
    }
    time_fills();
  }

  // Demand fill (MODEL.md §7, §9.5, C4, C6): assigned like a prefetch at `now`; returns it.
  Assignment demand(uint64_t id, uint32_t unit, uint64_t now) {
    const Assignment a = assign_fill(id, unit, now);
    mapper.get(id).assign(a);
    time_fills();
    return a;
  }
  uint64_t last_fill_done() const { return fills_.back().done; }
  // Fills assigned so far in this frame.
  size_t fill_count() const { return fill_base_ + fills_.size(); }

  // ---- rotation (prefetch mode) ----
  uint32_t writable_gen() const { return writable_gen_; }
  uint64_t timed_count() const { return timed_; }
  // The renderer needs the writable generation at time t: wait for its fills, rotate (MODEL.md §5).
  Wait rotate(uint64_t t) {
    const uint32_t k = writable_gen_;
    time_fills();
    Wait w;
    w.end = t;
    if (k < gen_last_fill_.size() && gen_last_fill_[k] != kNoFill) {
      const Fill& f = fill(gen_last_fill_[k]);
      w.end = std::max(t, f.done);
      const uint64_t from = std::max(t, f.ideal);
      w.bandwidth = w.end > from ? w.end - from : 0;
    }
    w.bank_wait = (w.end - t) - w.bandwidth;
    if (opened_ && open_gen_ == k) open_closed_ = true;
    writable_gen_ = k + 1;
    if (writable_time_.size() <= writable_gen_) writable_time_.resize(writable_gen_ + 1, 0);
    writable_time_[writable_gen_] = w.end;
    ++rotations;
    time_fills();
    return w;
  }

  // ---- slot contents ----
  uint64_t content(uint32_t slot, uint64_t now) {
    SlotState& s = slots[slot];
    if (s.pending != kNoSubcube && s.pending_done <= now) {
      s.current = s.pending;
      s.pending = kNoSubcube;
    }
    return s.current;
  }

  // Saturated-throughput measurement (rdram_channel.h): the first fill's first byte, the last one's last.
  Ticks first_data_start_ticks() const { return first_data_start_; }
  Ticks last_bus_done_ticks() const { return last_bus_done_; }

  // ---- blocking cache: write intervals [write_start, done) of timed fills, in order ----
  // Returns the end of the write interval covering cycle c, or c if none does.
  uint64_t write_block_end(uint64_t c) {
    while (block_next_ < timed_ && fill(block_next_).done <= c) ++block_next_;
    if (block_next_ < timed_ && fill(block_next_).write_start <= c) return fill(block_next_).done;
    return c;
  }
  // Start of the next write interval at or after c (UINT64_MAX if none is timed yet).
  uint64_t next_write_start(uint64_t c) {
    while (block_next_ < timed_ && fill(block_next_).done <= c) ++block_next_;
    return block_next_ < timed_ ? std::max(c, fill(block_next_).write_start) : UINT64_MAX;
  }

  std::vector<SlotState> slots;
  uint64_t rotations = 0;

 private:
  static constexpr size_t kNoFill = ~size_t{0};

  // Fills are kept in a window [fill_base_, fill_count()): a frame of a 512^3 volume assigns
  // millions, but only the untimed ones, the last K timed (done_{f-K} of the issue rule), the
  // write-block cursor's and the writable generation's last fill are ever looked at again.
  Fill& fill(size_t i) { return fills_[i - fill_base_]; }
  const Fill& fill(size_t i) const { return fills_[i - fill_base_]; }
  void retire_fills() {
    if (fills_.size() < 256) return;  // small enough to keep (and the small tests still retire)
    size_t keep = timed_ >= p_.channel.outstanding ? timed_ - p_.channel.outstanding : 0;
    if (p_.blocking) keep = std::min(keep, block_next_);
    if (writable_gen_ < gen_last_fill_.size() && gen_last_fill_[writable_gen_] != kNoFill)
      keep = std::min(keep, gen_last_fill_[writable_gen_]);
    if (keep < fill_base_ || keep - fill_base_ < fills_.size() / 2) return;
    fills_.erase(fills_.begin(), fills_.begin() + ptrdiff_t(keep - fill_base_));
    fill_base_ = keep;
  }

  bool is_resident(const MapperEntry* e, uint32_t M) const {
    return e && e->count > 0 && valid(e->newest) && uint64_t(e->newest.gen) + R_ >= uint64_t(M) + 1;
  }

  // Times every assigned fill whose bank is writable, in assignment order (MODEL.md §5). Channel
  // times are bus ticks; what the renderer sees is whole cycles:
  //   issue_f      = max(eligible_f, issue_{f-1}, bus_done_{f-K})
  //   data_start_f = max(issue_f + latency_f, bus_done_{f-1})
  //   bus_done_f   = data_start_f + xfer
  //   done_f       = ceil(bus_done_f) + store          (cycles: stored in the SRAM, usable)
  void time_fills() {
    const ChannelTiming& ch = p_.channel;
    while (timed_ < fill_count()) {
      Fill& f = fill(timed_);
      uint64_t eligible = f.processed;
      if (p_.prefetch) {
        if (f.gen > writable_gen_) break;
        eligible = std::max(eligible, writable_time_[f.gen]);
      }
      f.eligible = eligible;
      Ticks issue = std::max(Ticks(eligible) * kTicksPerCycle, last_issue_);
      if (timed_ >= ch.outstanding) issue = std::max(issue, fill(timed_ - ch.outstanding).bus_done);
      const uint64_t latency = rdram_->latency_ticks(f.id);
      const Ticks data_start = std::max(issue + latency, last_bus_done_);
      if (timed_ == 0) first_data_start_ = data_start;
      f.issue = uint64_t(issue / kTicksPerCycle);
      f.bus_done = data_start + ch.xfer_ticks;
      f.done = ticks_to_cycles_ceil(f.bus_done) + ch.store_cycles;
      f.write_start = std::max(f.issue, f.done > ch.write_cycles ? f.done - ch.write_cycles : 0);
      f.ideal = ticks_to_cycles_ceil(Ticks(eligible) * kTicksPerCycle + latency + ch.xfer_ticks) + ch.store_cycles;
      last_issue_ = issue;
      last_bus_done_ = f.bus_done;
      SlotState& s = slots[slot_index(Assignment{f.gen, f.slot, 0})];
      if (s.pending != kNoSubcube) s.current = s.pending;  // it completed before this fill was eligible
      s.pending = f.id;
      s.pending_done = f.done;
      ++timed_;
    }
  }

  MemoryParams p_;
  uint32_t R_;
  IRdram* rdram_;
  uint32_t open_gen_ = 0, open_count_ = 0;
  bool open_closed_ = false, opened_ = false;
  uint32_t writable_gen_ = 0;
  uint32_t newest_read_floor_ = 0;  // the newest generation a processed unit reads (§5 step 2)
  std::vector<uint64_t> writable_time_;
  std::vector<size_t> gen_last_fill_;
  std::vector<Fill> fills_;
  std::vector<uint64_t> gen_count_;  // process(): listed sub-cubes per valid generation (open_gen_ - gen)
  size_t fill_base_ = 0;
  size_t timed_ = 0, block_next_ = 0;
  Ticks last_issue_ = 0, last_bus_done_ = 0, first_data_start_ = 0;
};

}  // namespace volmem::replay
