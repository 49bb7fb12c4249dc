// The per-frame summary of FRAME_INFO (trace.proto FrameSummary, FORMAT.md §5 "FRAME_INFO summary"):
// per work unit the counts replay's analytic level needs (replay/MODEL.md §8), so that it never
// decodes the sub-cube or voxel streams. tracegen computes it at record time (tracegen/recorder.cpp);
// tracegen also records it cut for the segment heights asked for (FrameInfo.segment_summaries); replay
// computes it on the fly for traces written before format 1.1 and for other segment_rows.
//
// compute_frame_summary is one pass over the decoded sub-cube stream (and the voxel stream's rows and
// runs when present, never its samples): per touch one array read and write indexed by the sub-cube
// id, no hash lookup. Work units are the slices (segment_rows 0) or (segment, slice) pairs,
// segment-major (MODEL §1).
#pragma once
#include <cstdint>
#include <string>

#include "trace.pb.h"
#include "trace_model.h"

namespace volmem {

inline constexpr uint32_t kSummaryAgeBins = 16;    // need_age bins per unit (K)
inline constexpr uint32_t kSummaryStrideBins = 12;  // need_stride bins per unit
inline constexpr uint32_t kSummaryParityCounts = 6; // parity_changes per unit

// Requires frame.has_subcubes; uses the voxel rows (p0, step, runs) when frame.has_voxels.
// (compute_need_lists, need_lists.h, also gives the summary cut for slices, from the same pass.)
pb::FrameSummary compute_frame_summary(const FrameTrace& frame, uint32_t segment_rows);

namespace summary_detail {  // pieces compute_need_lists shares
uint32_t floor_log2(uint64_t d);
// Adds one run's parity changes along one axis (even and odd voxel candidates) to *even and *odd.
void add_parity_changes(int64_t first, int64_t step, uint32_t length, uint64_t* even, uint64_t* odd);
}  // namespace summary_detail

// Checks the recorded summaries (`summary` and each of `segment_summaries`) against their frame's counts
// (sample_count, row_count, subcube_touch_count) and their own shape, and that the segment summaries
// have distinct segment_rows in 1..grid_height-1. Throws volmem::Error(file, "frame F: summary.<field>"
// or "frame F: segment_summaries[i].<field>", problem) on the first inconsistency; a summary that
// passes is safe to index as documented in trace.proto.
void validate_frame_summary(const pb::FrameInfo& info, const std::string& file);
// The same checks of one of info's recorded summaries (`summary` or one of `segment_summaries`).
void validate_frame_summary(const pb::FrameInfo& info, const pb::FrameSummary& summary, const std::string& file);

// The recorded summary cut for segment_rows, or nullptr: `summary` for 0 and for segments at least as
// tall as the slice grid (one segment holds every row: the units are the slices), else the segment
// summary with that segment_rows.
const pb::FrameSummary* recorded_summary_for(const pb::FrameInfo& info, uint32_t segment_rows);

// Whether segment_rows cuts this frame's slices at all (a segment shorter than the slice grid).
bool segments_cut_slices(const pb::FrameInfo& info, uint32_t segment_rows);

// Unit count of a summary (its unit_samples length).
inline uint32_t summary_unit_count(const pb::FrameSummary& s) { return uint32_t(s.unit_samples_size()); }

}  // namespace volmem
