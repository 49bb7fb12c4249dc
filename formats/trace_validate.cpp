// FORMAT.md §10: validation of a decoded (or to-be-written) frame against its FrameInfo and the
// trace header. Apart from the codecs because it checks the decoded model, whatever bytes it came
// from, and both the reader and the writer run it. Cost: per row, touch and run; never per sample.
#include "trace_validate.h"

#include "frame_summary.h"
#include "status.h"
#include "trace.pb.h"

namespace volmem::trace_detail {

namespace {

struct VolumeLimits {
  int64_t dim[3] = {0, 0, 0};
  uint64_t grid_cells = 0;
};

VolumeLimits volume_limits(const pb::TraceHeader& h, uint32_t edge) {
  VolumeLimits v;
  v.dim[0] = h.volume().dim_x();
  v.dim[1] = h.volume().dim_y();
  v.dim[2] = h.volume().dim_z();
  if (edge >= 2) {
    v.grid_cells = 1;
    for (int a = 0; a < 3; ++a) v.grid_cells *= uint64_t((v.dim[a] + edge - 1) / edge);
  }
  return v;
}

// check_begins: sample_begin is derived by the reader; frames handed to the writer need not fill it.
void validate_rows(const FrameTrace& t, const pb::FrameInfo& info, bool check_begins) {
  const ChunkKind K = t.has_subcubes ? ChunkKind::kSubcube : ChunkKind::kVoxel;
  const pb::SliceGeometry& g = info.geometry();
  if (info.has_row_count() && info.row_count() != t.rows.size())
    problem(K, num(t.rows.size()) + " rows, frame info says " + num(info.row_count()));
  uint64_t samples = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (i && r.slice < t.rows[i - 1].slice) problem(K, "row " + num(i) + ": slice decreases (rows must be in render order)");
    if (g.slice_count() && r.slice >= g.slice_count())
      problem(K, "row " + num(i) + ": slice " + num(r.slice) + " >= slice count " + num(g.slice_count()));
    if (g.grid_height() && r.v >= g.grid_height())
      problem(K, "row " + num(i) + ": scanline " + num(r.v) + " >= grid height " + num(g.grid_height()));
    if (check_begins && r.sample_begin != samples) problem(K, "row " + num(i) + ": sample_begin is not the running sample count");
    samples += r.sample_count;
  }
  if (samples != info.sample_count())
    problem(K, "rows hold " + num(samples) + " samples, frame info says " + num(info.sample_count()));
}

void validate_subcubes(const FrameTrace& t, const pb::FrameInfo& info, const VolumeLimits& lim, uint32_t header_edge) {
  constexpr ChunkKind K = ChunkKind::kSubcube;
  if (t.subcube_edge < 2 || t.subcube_edge % 2) problem(K, "sub-cube edge " + num(t.subcube_edge) + " is not even and >= 2");
  if (header_edge && t.subcube_edge != header_edge)
    problem(K, "sub-cube edge " + num(t.subcube_edge) + " differs from the header's " + num(header_edge));
  uint64_t touch = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (r.touch_begin != touch) problem(K, "row " + num(i) + ": touches not contiguous in render order");
    if (touch + r.touch_count > t.touches.size()) problem(K, "row " + num(i) + ": touch range outside the touch list");
    uint32_t prev_ordinal = 0;
    for (uint32_t k = 0; k < r.touch_count; ++k) {
      const SubcubeTouch& s = t.touches[r.touch_begin + k];
      if (s.id >= lim.grid_cells)
        problem(K, "row " + num(i) + ": sub-cube id " + num(s.id) + " out of range (grid has " + num(lim.grid_cells) + ")");
      if (s.ordinal >= r.sample_count)
        problem(K, "row " + num(i) + ": touch ordinal " + num(s.ordinal) + " >= row samples " + num(r.sample_count));
      if (s.ordinal < prev_ordinal) problem(K, "row " + num(i) + ": touches not in first-touch order");
      prev_ordinal = s.ordinal;
    }
    touch += r.touch_count;
  }
  if (touch != t.touches.size()) problem(K, "touch list longer than the rows' touch counts");
  if (info.has_subcube_touch_count() && info.subcube_touch_count() != touch)
    problem(K, num(touch) + " touches, frame info says " + num(info.subcube_touch_count()));
}

// A row's positions are affine in the column, so each run's extreme positions are at its end columns.
void validate_voxels(const FrameTrace& t, const pb::FrameInfo& info, const VolumeLimits& lim) {
  constexpr ChunkKind K = ChunkKind::kVoxel;
  const uint32_t width = info.geometry().grid_width();
  __int128 limit[3];
  for (int a = 0; a < 3; ++a) limit[a] = __int128(lim.dim[a] - 1) * kFixedOne;
  uint64_t run_index = 0;
  static const char* const kAxis[3] = {"x", "y", "z"};
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (r.run_begin != run_index) problem(K, "row " + num(i) + ": runs not contiguous in render order");
    if (run_index + r.run_count > t.runs.size()) problem(K, "row " + num(i) + ": run range outside the run list");
    uint64_t prev_end = 0, samples = 0;
    for (uint32_t k = 0; k < r.run_count; ++k) {
      const ColumnRun& run = t.runs[r.run_begin + k];
      const uint64_t end = uint64_t(run.begin) + run.length;
      if (run.length == 0) problem(K, "row " + num(i) + ": empty run");
      if (run.begin < prev_end) problem(K, "row " + num(i) + ": runs overlap or are out of order");
      if (width && end > width) problem(K, "row " + num(i) + ": run ends at column " + num(end) + " > grid width " + num(width));
      for (int a = 0; a < 3; ++a) {
        const __int128 first = __int128(r.p0[a]) + __int128(run.begin) * r.step[a];
        const __int128 last = first + __int128(run.length - 1) * r.step[a];
        if (first < 0 || first >= limit[a] || last < 0 || last >= limit[a])
          problem(K, "row " + num(i) + ": sample outside the volume (axis " + kAxis[a] + ")");
      }
      prev_end = end;
      samples += run.length;
    }
    if (samples != r.sample_count) problem(K, "row " + num(i) + ": runs hold " + num(samples) + " samples, row says " + num(r.sample_count));
    run_index += r.run_count;
  }
  if (run_index != t.runs.size()) problem(K, "run list longer than the rows' run counts");
}

void validate_hashes(const FrameTrace& t, const pb::FrameInfo& info, bool check_subcube, bool check_voxel) {
  if (check_subcube && t.has_subcubes && info.has_subcube_hash()) {
    const uint64_t h = hash_subcube_stream(t);
    if (h != info.subcube_hash())
      problem(ChunkKind::kSubcube, "sub-cube stream hash mismatch (recorded " + hex64(info.subcube_hash()) +
                                       ", decoded " + hex64(h) + ")");
  }
  if (check_voxel && t.has_voxels && info.has_voxel_hash()) {
    const uint64_t h = hash_voxel_stream(t);
    if (h != info.voxel_hash())
      problem(ChunkKind::kVoxel, "voxel stream hash mismatch (recorded " + hex64(info.voxel_hash()) + ", decoded " +
                                     hex64(h) + ")");
  }
}

}  // namespace

// Everything FORMAT.md §Validation lists; info is passed apart so the writer can check a completed copy.
void validate_frame_against(const FrameTrace& t, const pb::FrameInfo& info, const pb::TraceHeader& header,
                            bool check_begins, bool check_subcube_hash, bool check_voxel_hash) {
  if (!t.has_subcubes && !t.has_voxels) return;
  const ChunkKind K = t.has_subcubes ? ChunkKind::kSubcube : ChunkKind::kVoxel;
  const VolumeLimits lim = volume_limits(header, t.subcube_edge);
  if (lim.dim[0] < 2 || lim.dim[1] < 2 || lim.dim[2] < 2) problem(K, "header gives no volume dimensions (>= 2 each)");
  validate_rows(t, info, check_begins);
  const uint32_t header_edge = header.renderer().has_subcube_edge() ? header.renderer().subcube_edge() : 0;
  if (t.has_subcubes) validate_subcubes(t, info, lim, header_edge);
  if (t.has_voxels) validate_voxels(t, info, lim);
  validate_hashes(t, info, check_subcube_hash, check_voxel_hash);
  if (info.has_summary() || info.segment_summaries_size() > 0) {  // shape and sums only: a recomputation would cost a pass per read
    try {
      validate_frame_summary(info, "");
    } catch (const Error& e) {
      problem(ChunkKind::kFrameInfo, e.place() + ": " + e.problem());
    }
  }
}

bool header_lists(const pb::TraceHeader& h, const char* level) {
  for (const std::string& l : h.levels())
    if (l == level) return true;
  return false;
}

}  // namespace volmem::trace_detail
