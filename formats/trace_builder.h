// Building a trace frame from a plain list of sample positions, for renderers other than tracegen
// (FORMAT.md §Writer API for other renderers). A foreign renderer hands over its samples in render
// order (slice by slice, scanline by scanline) with their exact fixed-point positions; FrameBuilder
// derives everything else the container stores:
//   - the voxel stream's predictive rows (p0, step, run masks of active columns), exact by
//     construction: every row is checked to decode to the very positions that were given;
//   - the sub-cube stream (per row, first touches in render order with the ordinal of the touching
//     sample) for the sub-cube edge n;
//   - the FrameInfo counts and both stream hashes.
// The result goes to TraceWriter::add_frame like any frame tracegen records.
#pragma once
#include <cstdint>
#include <vector>

#include "trace_model.h"

namespace volmem {

// Sentinel for "the renderer does not know the sample's column in the scanline".
inline constexpr int64_t kUnknownColumn = -1;

class FrameBuilder {
 public:
  // dims: volume dimensions in voxels; subcube_edge: n (even, >= 2). Throws volmem::Error if invalid.
  FrameBuilder(uint32_t frame, const uint32_t dims[3], uint32_t subcube_edge);

  // One sample, in render order. slice never decreases; within a slice, scanline v never decreases
  // and a scanline's samples are contiguous. column is the sample's index in the scanline (strictly
  // increasing within the scanline) or kUnknownColumn. x, y, z are fixed point (kFracBits) and must
  // satisfy 0 <= p < (dim-1) * kFixedOne so the 2x2x2 neighbourhood lies inside the volume.
  // Throws volmem::Error(place "sample <k>") on any violation.
  void add_sample(uint32_t slice, uint32_t v, int64_t column, int64_t x, int64_t y, int64_t z);

  uint64_t samples() const { return sample_count_; }

  // Finishes the frame: rows, runs, touches, info (frame, sample_count, row_count, touch count,
  // subcube_hash, voxel_hash). The caller may then fill info.camera / info.geometry. The builder is
  // left empty and may be reused for the next frame (set_frame).
  FrameTrace finish();
  void set_frame(uint32_t frame) { frame_ = frame; }

  // How rows were derived (for reports and tests): rows that matched one arithmetic progression,
  // and scanlines that had to be split into several records because their positions did not.
  struct Stats {
    uint64_t progression_rows = 0;
    uint64_t split_scanlines = 0;
    uint64_t inherited_steps = 0;  // single-sample rows whose step was taken from a neighbouring row
  };
  const Stats& stats() const { return stats_; }

 private:
  struct Pending {
    int64_t column;
    int64_t p[3];
  };
  void flush_scanline();
  void emit_row(const Pending* s, size_t count);
  void resolve_single_rows();
  bool touched_in_row(uint64_t id);
  void reset_row_set();

  uint32_t frame_;
  uint32_t dims_[3];
  uint32_t n_;
  uint64_t grid_[3];
  int64_t limit_[3];
  FrameTrace out_;
  std::vector<Pending> scanline_;
  bool have_scanline_ = false;
  uint32_t cur_slice_ = 0, cur_v_ = 0;
  uint64_t sample_count_ = 0;
  Stats stats_;
  // single-sample rows whose step is unknown: (row index, column, position) fixed up in finish()
  struct Unresolved {
    size_t row;
    int64_t column;
    int64_t p[3];
  };
  std::vector<Unresolved> unresolved_;
  // open-addressing set of the sub-cube ids touched by the current row (stamped, never cleared)
  std::vector<uint64_t> set_ids_;
  std::vector<uint32_t> set_stamp_;
  uint32_t stamp_ = 0;
  size_t set_used_ = 0;
};

}  // namespace volmem
