// `analysis profile REPORT.json --out DIR [--frame K]`: where a frame loses time. Reads the
// per-work-unit profile that `replay run --profile` puts in each frame (FrameStats.profile, MODEL.md
// §3 "Per-work-unit profile") and writes DIR/profile_frameK.{dat,gp,png}: the stall causes stacked
// over the frame's work units (x = slice, or work-unit index with segments; y = cycles), the busy
// cycles (cycles - stalls = the critical pipeline's samples, about samples / P) as the bottom layer.
// The .gp uses paths relative to DIR (rerun it there with `gnuplot profile_frameK.gp`). Prints the
// frame's breakdown and its worst units by stall cycles.
#pragma once
#include <cstdint>
#include <string>

#include "report.pb.h"

namespace volmem::analysis {

struct ProfileOptions {
  std::string report;        // REPORT.json
  std::string out;           // DIR
  int64_t frame = -1;        // frame number as in the report; -1: the report's first frame
  uint32_t top = 5;          // worst units listed
};

// The frame to plot, checked: it exists and carries a profile whose units sum to its totals.
// Throws volmem::Error(report path, place, problem).
const pb::FrameStats& profile_frame(const pb::ReplayReport& r, const std::string& path, int64_t frame);

// The .dat (CSV with a '#' header line), the gnuplot script for it and the text summary.
std::string profile_dat(const pb::FrameStats& f, bool segmented);
std::string profile_gnuplot(const pb::ReplayReport& r, const pb::FrameStats& f, const std::string& stem,
                            const std::string& report_name, bool segmented);
std::string profile_summary(const pb::ReplayReport& r, const pb::FrameStats& f, uint32_t top);

// The whole command; returns the exit status (0; 1 if gnuplot is missing or fails).
int run_profile(const ProfileOptions& o);

}  // namespace volmem::analysis
