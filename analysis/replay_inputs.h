// Whether a replay report on disk can stand for a replay about to be run: the check behind reusing
// finished results in `analysis sweep`, `analysis collect` and `analysis report` (a result is reused
// only if the inputs it records are this run's; never because a file of the right name exists).
#pragma once
#include <string>
#include <vector>

#include "report.pb.h"

namespace volmem::analysis {

// "<bytes> bytes, xxh3 <hex>" of the whole trace file (streamed; ~0.1 s per GB). Throws
// volmem::Error naming the file when it cannot be read.
std::string trace_fingerprint(const std::string& trace_path);

// The inputs of one replay apart from the trace: the config file, the --set overrides in order
// and the fidelity.
struct ReplayInputs {
  std::string config;
  std::vector<std::string> overrides;
  std::string fidelity;
};

// "" when `report` was replayed with these inputs by this volmem; otherwise the first input that
// differs, worded for an error message: the effective config (the config file's content with the
// overrides applied, defaults filled), the fidelity or the tool version. The trace is the caller's
// to compare (by path and fingerprint).
std::string replay_inputs_differ(const pb::ReplayReport& report, const ReplayInputs& inputs);

// The error for results made with other inputs: "<dir>: N earlier result(s) ... (first; ...): pass
// --force to ... , or choose another --out". `what` names the results ("finished point(s)").
[[noreturn]] void refuse_stale_results(const std::string& dir, const std::string& what,
                                       const std::vector<std::string>& stale, const std::string& force_does);

}  // namespace volmem::analysis
