// Quiet-cycle counting (MODEL.md §10 fact 4): the timing level's cycles in which every pipeline's
// next generated sample needs no memory-system action and no slot check are only counting, so the
// cycle loop (replay/engine_frame.h) advances time over a run of them in bulk.
#pragma once
#include <algorithm>
#include <bit>
#include <cstdint>

#include "pipe_state.h"
#include "sample_generator.h"

namespace volmem::replay {

// The quiet-cycle scan (below): from cycle i to end, the first whose sample needs attention, i.e.
// has an action or misses a unit outside ok (and, for two pipelines, both miss a unit when ports are
// contended: clash = 0xFF). A plain loop: stretches are short (a few samples between actions), so
// 16-wide SSE2 steps cost more instructions than they save (callgrind, 128^3 perspective frame).
inline uint64_t first_busy(const GeneratedBlock* a, uint32_t pa, uint8_t oka, uint64_t i, uint64_t end) {
  const uint8_t *act = a->action + pa, *miss = a->miss + pa;
  const uint8_t nok = uint8_t(~oka);
  while (i < end && !(act[i] | (miss[i] & nok))) ++i;
  return i;
}

inline uint64_t first_busy(const GeneratedBlock* a, uint32_t pa, uint8_t oka, const GeneratedBlock* b, uint32_t pb,
                           uint8_t okb, uint8_t clash, uint64_t i, uint64_t end) {
  const uint8_t *act0 = a->action + pa, *miss0 = a->miss + pa, *act1 = b->action + pb, *miss1 = b->miss + pb;
  const uint8_t nok0 = uint8_t(~oka), nok1 = uint8_t(~okb);
  while (i < end && !(act0[i] | act1[i] | (miss0[i] & nok0) | (miss1[i] & nok1) | (miss0[i] & miss1[i] & clash))) ++i;
  return i;
}

// A generated sample's cache work when it needs nothing from the memory system; false if it does.
template <class PipeT, class ResolutionT>
[[gnu::always_inline]] inline bool known_action(PipeT& p, uint32_t at, ResolutionT& res) {
  const Generated g = p.gen.blk->at(at);
  if (g.action == kMerge) {
    res.merge_from_siblings(p.reads, g.units, g.merge_xor);
    return true;
  }
  p.gen.load_base(at, p.sample);
  p.sample.miss = g.miss;
  uint64_t pending[8];
  return res.known_reads(p.sample, p.reads, g.units, pending) == 0;
}

// From cycle c, the cycles in which every one of the NP pipelines takes a generated sample that
// needs no memory-system action (its reads are cached or resolved earlier in the work unit) and no
// slot check, and no two pipelines miss at the same unit (when ports are contended): each sample
// completes in its own cycle and nothing else happens (MODEL.md §2, §3), so they are counted in
// bulk, at most max_cycles. `timed`: the memory system's count of timed fills. refill(p) gives a
// pipeline its next generated block. Returns how many; 0 if the next cycle needs the full
// treatment. The cache work of the sample it stops at may already be done; the cycle loop repeats
// it, to the same effect.
template <uint32_t NP, class PipeT, class ResolutionT, class RefillT>
uint64_t quiet_cycles(PipeT* pipes, ResolutionT& res, uint64_t timed, uint64_t c, bool contended,
                      uint64_t max_cycles, RefillT&& refill) {
  PipeT* pp[NP];
  uint64_t n = max_cycles;
  for (uint32_t k = 0; k < NP; ++k) {
    PipeT& p = pipes[k];
    if (p.run.in_progress || p.run.todo == 0) return 0;
    if (p.gen.consumed()) refill(p);
    n = std::min<uint64_t>(n, p.gen.len - p.gen.pos);
    pp[k] = &p;
  }
  uint8_t ok[NP];
  uint64_t limit = UINT64_MAX;  // cycles from c + limit on need a slot check
  auto refresh = [&](uint32_t k, uint64_t i) {
    const UnitReads& r = pp[k]->reads;
    ok[k] = r.ok_timed == timed && c + i < r.ok_until ? r.ok_mask : 0;
    if (ok[k]) limit = std::min(limit, r.ok_until - c);
  };
  for (uint32_t k = 0; k < NP; ++k) refresh(k, 0);
  const uint8_t clash = NP > 1 && contended ? 0xFF : 0;
  uint64_t i = 0;
  for (; i < n && i < limit; ++i) {
    // The common stretch first, a branch per cycle: no action, no check, no clash.
    const uint64_t end = std::min(n, limit);
    if constexpr (NP == 1) {
      i = first_busy(pp[0]->gen.blk, pp[0]->gen.pos, ok[0], i, end);
    } else {
      i = first_busy(pp[0]->gen.blk, pp[0]->gen.pos, ok[0], pp[1]->gen.blk, pp[1]->gen.pos, ok[1], clash, i, end);
    }
    if (i == end) break;
    uint8_t any = 0;
    for (uint32_t k = 0; k < NP; ++k) {
      const uint32_t at = pp[k]->gen.pos + uint32_t(i);
      const Generated g = pp[k]->gen.blk->at(at);
      if (g.action) {
        if (!known_action(*pp[k], at, res)) goto stop;
        refresh(k, i);
      }
      if (g.miss & ~ok[k]) goto stop;
      if (g.miss & any) goto stop;
      any |= g.miss & clash;
    }
  }
stop:
  if (i == 0) return 0;
  for (PipeT* p : pp) {
    p->gen.pos += uint32_t(i);
    p->run.todo -= i;
    p->run.samples += i;
    p->run.last_done = c + i - 1;
  }
  return i;
}

}  // namespace volmem::replay
