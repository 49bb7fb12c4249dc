// The per-frame summary of FRAME_INFO (trace.proto FrameSummary, FORMAT.md §5 "FRAME_INFO summary"):
// per work unit the counts replay's analytic level needs (replay/MODEL.md §8), so that it never
// decodes the sub-cube or voxel streams. tracegen computes it at record time (tracegen/recorder.cpp);
// replay computes it on the fly for traces written before format 1.1 and for segment_rows > 0.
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
pb::FrameSummary compute_frame_summary(const FrameTrace& frame, uint32_t segment_rows);

// Checks a recorded summary against its frame's counts (sample_count, row_count, subcube_touch_count)
// and its own shape. Throws volmem::Error(file, "frame F: summary.<field>", problem) on the first
// inconsistency; a summary that passes is safe to index as documented in trace.proto.
void validate_frame_summary(const pb::FrameInfo& info, const std::string& file);

// Unit count of a summary (its unit_samples length).
inline uint32_t summary_unit_count(const pb::FrameSummary& s) { return uint32_t(s.unit_samples_size()); }

}  // namespace volmem
