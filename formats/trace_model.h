// The decoded, in-memory form of one frame of a trace. Columnar and flat (no per-row allocation) so
// replay's hot loops walk plain arrays. The container (trace_io.h) converts between this and the
// protobuf stream messages of trace.proto.
#pragma once
#include <cstdint>
#include <vector>

#include "huge_pages.h"
#include "trace.pb.h"

namespace volmem {

// Sample positions are fixed point with kFracBits fraction bits, in voxel units: the sample at
// integer position (x,y,z) lies exactly on voxel (x,y,z). A sample's 2x2x2 neighbourhood has base
// floor(p) and weights frac(p); the renderer only takes samples with 0 <= p < (dim-1) on every axis,
// so the neighbourhood is always inside the volume. 16 fraction bits in int64 arithmetic leave the
// position error at <= 2^-17 voxel for volumes up to 2^46 voxels per edge; stored positions fit int32
// for edges up to 32767.
inline constexpr int kFracBits = 16;
inline constexpr int64_t kFixedOne = int64_t{1} << kFracBits;

// A run of active sample columns [begin, begin+length) in a scanline row.
struct ColumnRun {
  uint32_t begin = 0;
  uint32_t length = 0;
};

// First touch of a sub-cube within a row: which sub-cube, and the ordinal (0-based, counting only the
// row's active samples) of the first sample whose 2x2x2 neighbourhood reaches into it.
// 8 bytes: a 512^3 frame holds ~54 M of them (a 64-bit id, 16 bytes with padding, doubled the memory a
// recording touches and every pass over the stream reads). The id is 32 bits: grids up to 2^32 sub-cubes
// (with 4^3 sub-cubes a 6500^3 volume); the wire format's ids are 64-bit, and a reader refuses a stream
// with a larger id (trace_codec.cpp), tracegen a volume whose grid is larger.
struct SubcubeTouch {
  uint32_t id = 0;       // x + gx*(y + gy*z) over the sub-cube grid (ceil(dim/n) per axis)
  uint32_t ordinal = 0;
};
static_assert(sizeof(SubcubeTouch) == 8);
inline constexpr uint64_t kMaxSubcubeIds = uint64_t{1} << 32;  // ids SubcubeTouch holds: 0..2^32-1

// One scanline row of one slice, in render order.
struct RowRecord {
  uint32_t slice = 0;
  uint32_t v = 0;                 // scanline index in the resample grid
  uint32_t sample_count = 0;      // active samples (sum of run lengths)
  uint64_t sample_begin = 0;      // ordinal of the row's first sample within the frame
  uint32_t touch_begin = 0, touch_count = 0;  // into FrameTrace::touches
  // Voxel level only (valid when FrameTrace::has_voxels):
  int64_t p0[3] = {0, 0, 0};      // fixed-point position of column 0
  int64_t step[3] = {0, 0, 0};    // fixed-point step per column
  uint32_t run_begin = 0, run_count = 0;      // into FrameTrace::runs
};

// Since format 1.2 (FORMAT.md §5 "Need lists", formats/need_lists.h): per work unit (slice, render
// order) its distinct sub-cubes in first-touch order, each with where its first touch lies and how
// far its touches reach, so that the sub-cube fidelity level needs no stream decode.
// 24 bytes (a 64-bit id made it 32 with padding: ~12 M entries per 512^3 paper frame); the id is 32 bits
// as SubcubeTouch's (a reader refuses larger ones, need_lists.cpp).
struct NeedEntry {
  uint64_t first = 0;     // unit ordinal of the first touch (earlier rows' samples + touch ordinal)
  uint64_t last = 0;      // unit ordinal of the first touch in the last touching row, minus first
  uint32_t id = 0;
  uint32_t row_span = 0;  // last touching row - first touching row (rows with samples; 0: one row)
};
static_assert(sizeof(NeedEntry) == 24);
struct NeedUnit {
  uint32_t slice = 0;
  uint32_t entry_begin = 0, entry_count = 0;  // into FrameTrace::need
};

// A frame's arrays, hundreds of megabytes at 512^3: on huge pages where the kernel has them.
template <class T>
using FrameVector = std::vector<T, HugePageAllocator<T>>;

struct FrameTrace {
  pb::FrameInfo info;
  uint32_t subcube_edge = 0;
  bool has_subcubes = false;
  bool has_voxels = false;
  FrameVector<RowRecord> rows;          // render order: slice-major, then v ascending
  FrameVector<SubcubeTouch> touches;
  FrameVector<ColumnRun> runs;
  bool has_need = false;               // need_units/need hold the frame's Need lists
  std::vector<NeedUnit> need_units;
  FrameVector<NeedEntry> need;

  uint64_t sample_count() const { return info.sample_count(); }
};

// Visit every sample of a row in order: f(column, x, y, z) with fixed-point int64 positions.
template <class F>
inline void for_each_sample(const FrameTrace& t, const RowRecord& r, F&& f) {
  for (uint32_t k = 0; k < r.run_count; ++k) {
    const ColumnRun& run = t.runs[r.run_begin + k];
    int64_t x = r.p0[0] + int64_t(run.begin) * r.step[0];
    int64_t y = r.p0[1] + int64_t(run.begin) * r.step[1];
    int64_t z = r.p0[2] + int64_t(run.begin) * r.step[2];
    for (uint32_t c = run.begin; c < run.begin + run.length; ++c) {
      f(c, x, y, z);
      x += r.step[0]; y += r.step[1]; z += r.step[2];
    }
  }
}

// Hashes of the decoded streams (XXH3-64), recorded by tracegen and re-computed by replay to prove the
// decode exact. Definitions (byte sequences hashed) are in FORMAT.md.
uint64_t hash_subcube_stream(const FrameTrace& t);
uint64_t hash_voxel_stream(const FrameTrace& t);

}  // namespace volmem
