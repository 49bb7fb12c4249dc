// One pipeline's state in the voxel-level cycle loop (replay/engine_frame.h), split by who reads and
// writes each part: the cycle loop (PipeChunk, SampleInFlight), the sub-cube resolution
// (UnitReads, replay/sample_resolution.h), the timing level's generated stream (BlockCursor,
// MODEL.md §10) and the data level's plain per-sample path (PlainPath).
#pragma once
#include <cstdint>

#include "sample_generator.h"

namespace volmem::replay {

// Progress through the pipeline's chunk of the current work unit (MODEL.md §1, §2) and the counters
// the unit's statistics are taken from.
struct PipeChunk {
  uint32_t index = 0;        // the pipeline's number, 0..P-1
  uint64_t todo = 0;         // samples of the chunk not yet completed
  bool in_progress = false;  // a sample has been taken and not yet completed
  uint64_t contention = 0, last_done = 0, samples = 0;  // per work unit
};

// The sample in progress: its post-cache misses, the reads not yet granted a port (§3) and its
// base voxel, where the resolution finds its sub-cubes.
struct SampleInFlight {
  uint8_t miss = 0, rem = 0;
  uint32_t bx = 0, by = 0, bz = 0;
};

// Per memory unit: the sub-cube its last read resolved to and the cached slot check of that read
// (MODEL.md §9.2, §10 facts 3 and 4). Valid for one work unit (epoch).
struct UnitReads {
  uint64_t read_id[8] = {};  // the sub-cube each missing unit reads for the sample in progress
  uint64_t cached_id[8] = {};
  uint32_t cached_slot[8] = {}, cached_gen[8] = {}, cached_epoch[8] = {};
  uint32_t read_off[8] = {};  // data level: the voxel's offset in its sub-cube
  // Slot checks: unit u's check holds while no fill is timed (verified_timed) and before
  // verified_until. Summary: every unit in ok_mask was verified at timed count ok_timed and stays
  // verified before cycle ok_until, so a sample missing only those units needs no slot check.
  uint64_t verified_timed[8] = {}, verified_until[8] = {};
  uint8_t ok_mask = 0;
  uint64_t ok_timed = 0, ok_until = 0;
};

// Timing level: the generated block being consumed (sample_generator.h, MODEL.md §10.1).
struct BlockCursor {
  const GeneratedBlock* blk = nullptr;
  uint32_t pos = 0, len = 0;
  bool consumed() const { return pos == len; }
  // The base voxel of generated sample `at`, where the resolution looks for it.
  void load_base(uint32_t at, SampleInFlight& s) const {
    s.bx = blk->base[0][at];
    s.by = blk->base[1][at];
    s.bz = blk->base[2][at];
  }
};

// Data level (plain path, MODEL.md §2, §9.1): the cursor over the chunk, the post-caches and the
// values the units delivered.
template <class PostCacheT>
struct PlainPath {
  SampleCursor cur;
  bool have_last = false;
  uint32_t cand[3][2] = {{~0u, ~0u}, {~0u, ~0u}, {~0u, ~0u}};  // single-entry post-caches
  uint64_t key[8] = {};
  uint16_t uval[8] = {};
  PostCacheT pc[8];
};

template <class PostCacheT>
struct Pipe {
  PipeChunk run;
  SampleInFlight sample;
  UnitReads reads;
  BlockCursor gen;
  PlainPath<PostCacheT> plain;
};

}  // namespace volmem::replay
