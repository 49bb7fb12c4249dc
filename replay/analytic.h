// Analytic fidelity level (MODEL.md §8): a closed-form estimate of a replay from per-work-unit counts
// and the memory config, without replaying samples. replay::run_replay calls it for Fidelity::kAnalytic
// and then fills the fields common to every level (tool_version, trace, config_name, config, sram; the
// hazard_log stays empty).
//
// estimate_analytic itself fills: fidelity ("analytic"), models, dropped, frame_first, frame_count,
// frames (one FrameStats per replayed frame, the frames of options.frames, refused if beyond the trace),
// totals (sums; fps = frames / total frame time), replay_speed (its own wall time, samples/s,
// threads = 1) and analytic_summary. The counts are each frame's FRAME_INFO summary
// (formats/frame_summary.h) when it was recorded for the config's segment_rows: then it reads only
// FRAME_INFO chunks. Otherwise (traces before format 1.1, other segment_rows) it computes the summary
// from the decoded sub-cube stream (and the voxel stream's rows) and says so in analytic_summary.
// It validates the config (validate_memory_config) and throws volmem::Error on a trace without the
// sub-cube stream (when it needs it), with a sub-cube edge different from the config's, or with a
// summary that contradicts its frame (validate_frame_summary).
//
// estimate_analytic_summary is the per-frame formula on a summary; estimate_analytic_frame computes
// the summary of a decoded frame first (for tests and callers that already hold a FrameTrace).
#pragma once
#include <cstdint>

#include "memory.pb.h"
#include "replay.h"
#include "report.pb.h"
#include "trace_io.h"
#include "trace_model.h"

namespace volmem::replay {

pb::ReplayReport estimate_analytic(const TraceReader& trace, const pb::MemoryConfig& config,
                                   const ReplayOptions& options);

pb::FrameStats estimate_analytic_summary(const pb::FrameInfo& info, const pb::FrameSummary& summary,
                                         const pb::MemoryConfig& config, const uint32_t dims[3]);

// dims: the volume dimensions (from the trace header), used for the effective bank size.
pb::FrameStats estimate_analytic_frame(const FrameTrace& frame, const pb::MemoryConfig& config,
                                       const uint32_t dims[3]);

// The effects the analytic level models and drops (for the report's models/dropped lists).
void describe_analytic_level(pb::ReplayReport* report);

}  // namespace volmem::replay
