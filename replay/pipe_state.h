// One pipeline's state in the voxel-level cycle loop (replay/engine_frame.h), split by who reads and
// writes each part: the cycle loop (PipeChunk, SampleInFlight), the sub-cube resolution
// (UnitReads, replay/sample_resolution.h), the generated stream (BlockCursor, MODEL.md §10) and
// the data level's voxel values (DataValues, MODEL.md §10.3).
#pragma once
#include <cstdint>
#include <vector>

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

// A resolved read of a sub-cube: its assignment (generation, slot) in work unit `epoch` and the cached
// slot check of that read (MODEL.md §9.2, §10 facts 3 and 4): the check holds while no fill is timed
// (verified_timed) and before cycle verified_until.
struct UnitRead {
  uint64_t id = 0;
  uint32_t epoch = 0, gen = 0, slot = 0;
  uint64_t verified_timed = 0, verified_until = 0;
};

// Per memory unit: the resolved read its last read used. With a prefetcher that is a record of the
// resolution's per-work-unit pool (sample_resolution.h), shared by every unit and pipeline that reads
// the same sub-cube in the work unit (its assignment does not change within the unit, §10 fact 3,
// and a slot check is a function of slot, sub-cube and time, so one check serves them all); taking
// a resolution or a sibling's (merge) is one pointer copy. Without one, each unit has its own (own[]).
struct UnitReads {
  UnitRead* rec[8] = {};
  // Summary: every unit in ok_mask was verified at timed count ok_timed and stays verified before
  // cycle ok_until, so a sample missing only those units needs no slot check.
  uint8_t ok_mask = 0;
  uint64_t ok_timed = 0, ok_until = 0;
  // The sample in progress: the missing units whose read needs resolution (known_reads) and the
  // sub-cube each of them reads.
  uint8_t read_pending = 0;
  uint64_t read_id[8] = {};
  UnitRead own[8];  // no prefetcher: each unit's own resolution
  // known_reads()'s answer for the sample it last left reads pending on (the quiet-cycle scan
  // stops there and the cycle loop asks again): valid while memo_stamp is the resolution's stamp.
  uint64_t memo_stamp = 0;
  uint32_t memo_base[3] = {};
  uint8_t memo_units = 0;
  int memo_n = 0;
  uint64_t memo_pending[8] = {};
};

// The generated block being consumed (sample_generator.h, MODEL.md §10.1).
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

// Data level (MODEL.md §10.3): a sample whose slot check found another sub-cube in a missing
// unit's slot. `ordinal` counts the pipeline's samples in its chunk of the work unit; held[u] is what
// unit u's slot held in the cycle the sample completed (kNoSubcube: nothing yet).
struct WrongRead {
  uint64_t ordinal = 0;
  uint8_t units = 0;
  uint64_t held[8] = {};
};

// Data level: the pipeline's cursor over its chunk when its values are read after the work unit,
// its post-caches with their values, the values the units delivered last, and the wrong reads the
// cycle loop noted in the current work unit.
template <class PostCacheT>
struct DataValues {
  SampleCursor cur;
  bool have_last = false;
  bool exact = true;  // no wrong read yet this frame: every post-cache value is the volume's voxel
  uint32_t last_base[3] = {};
  uint32_t cand[3][2] = {{~0u, ~0u}, {~0u, ~0u}, {~0u, ~0u}};  // single-entry post-caches
  uint16_t uval[8] = {};
  PostCacheT pc[8];
  std::vector<WrongRead> wrong;
};

template <class PostCacheT>
struct Pipe {
  PipeChunk run;
  SampleInFlight sample;
  UnitReads reads;
  BlockCursor gen;
  DataValues<PostCacheT> data;
};

}  // namespace volmem::replay
