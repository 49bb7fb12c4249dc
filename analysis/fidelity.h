// `analysis fidelity TRACE --config C.pbtxt [--set f=v]... [--frames A:B] [--json OUT] [--markdown OUT]`:
// the speed-versus-accuracy study (DESIGN §4, issue 5). Runs all four fidelity levels (data, timing,
// subcube, analytic) on the same trace through replay::run_replay and reports, for each level, its
// wall time, its speed-up over `data` and its error against `data` in cycles, fps and each stall
// cause — as a text table on stdout and, with --json, as a JSON object.
#pragma once
#include <string>
#include <vector>

#include "memory.pb.h"
#include "replay.h"
#include "report.pb.h"
#include "trace_io.h"

namespace volmem::analysis {

struct FidelityLevelResult {
  replay::Fidelity level;
  pb::ReplayReport report;
  double cpu_seconds = 0;  // process CPU time of the level (all threads): robust on a loaded machine
};

// Runs the levels in order (data first: the reference for the errors). `threads` as ReplayOptions.
std::vector<FidelityLevelResult> run_fidelity_study(const TraceReader& trace, const pb::MemoryConfig& config,
                                                    uint32_t frame_first, uint32_t frame_end, unsigned threads,
                                                    const std::vector<replay::Fidelity>& levels);

// The ladder as a Pareto front, one row per level: CPU time per frame (the level's process CPU time
// over its frames), speed-up over `timing` (NaN when timing was not run), errors against the first
// level (cycles, relative; each stall cause as a share of its cycles) and `error_pct`, the largest of
// their magnitudes. A level is dominated by another that is no slower and no less accurate (and
// strictly one of the two); `dominated_by` names the first such level, "" on the front.
struct ParetoRow {
  replay::Fidelity level;
  double cpu_ms_per_frame = 0, speedup_vs_timing = 0, cycles_error_pct = 0, error_pct = 0;
  double stall_error_pct[5] = {0, 0, 0, 0, 0};  // replay::kStallCauses order
  std::string dominated_by;
};
std::vector<ParetoRow> fidelity_pareto(const std::vector<FidelityLevelResult>& results);
std::string fidelity_pareto_text(const std::vector<FidelityLevelResult>& results, bool markdown);

// The study as a table (text or Markdown), followed by the Pareto table and as JSON (errors relative to the first result, `data`).
std::string fidelity_table_text(const std::vector<FidelityLevelResult>& results, bool markdown);
std::string fidelity_json(const std::vector<FidelityLevelResult>& results, const std::string& trace_path,
                          const std::string& config_name);

}  // namespace volmem::analysis
