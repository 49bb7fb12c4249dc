// A small cycle-by-cycle reference simulator of replay/MODEL.md, used only in tests.
//
// Written for obviousness, not speed: one loop iteration per pipeline cycle, plain std::map /
// std::vector state, every rule of MODEL.md (§1-§7, §9 and the Clarifications C1-C8) spelled out
// where it applies. It is written from MODEL.md alone, independently of the fast engine in replay/,
// so that two implementations of one specification can be compared cycle for cycle.
//
// Only for small volumes and short paths: a 32^3 volume with a 32x32 image replays in well under a
// second; a 512^3 frame would take hours.
#pragma once
#include <cstdint>
#include <functional>
#include <vector>

#include "memory.pb.h"
#include "trace_model.h"

namespace volmem::reference {

enum StallCause { kDemandMiss = 0, kBankWait, kWriteBlock, kBandwidth, kPortContention, kStallCauses };
const char* stall_cause_name(int cause);

struct FrameResult {
  uint64_t samples = 0;
  uint64_t cycles = 0;
  uint64_t ideal_cycles = 0;
  uint64_t stalls[kStallCauses] = {0, 0, 0, 0, 0};
  uint64_t hazards = 0;
  uint64_t main_cache_reads = 0;
  uint64_t post_cache_hits = 0;
  uint64_t rdram_bytes = 0;
  uint64_t subcube_fills = 0;
  uint64_t bank_rotations = 0;
  uint64_t subcubes_touched = 0;
  uint64_t max_unit_reads = 0;
};

// The rows (indices into FrameTrace::rows) of one work unit, in render order.
struct WorkUnit {
  uint32_t slice = 0;
  uint32_t segment = 0;
  std::vector<uint32_t> rows;
};

// Work units of a frame for segment_rows S_z (MODEL §1).
std::vector<WorkUnit> work_units(const FrameTrace& frame, uint32_t segment_rows);

// Need(w) for GEOMETRIC prefetch, supplied by the caller (MODEL §9.7: the scan conversion is the
// engine's replay::geometric_need(), not re-derived here). Empty function: ORACLE Need is used even
// when the config says GEOMETRIC.
using NeedFunction = std::function<std::vector<uint64_t>(const FrameTrace&, const WorkUnit&)>;

struct SimSetup {
  uint32_t dims[3] = {0, 0, 0};
  uint64_t bank_size_voxels = 0;  // effective bank size (over all 8 units)
  NeedFunction geometric_need;    // used when config.prefetch.mode == GEOMETRIC
};

// Replays one frame (voxel and sub-cube streams needed) through the configured memory system.
// Throws std::logic_error when one of its own self-checks fails (e.g. T_w != samples + stalls).
FrameResult simulate_frame(const FrameTrace& frame, const pb::MemoryConfig& config, const SimSetup& setup);

}  // namespace volmem::reference
