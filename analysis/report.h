// `analysis report --trace T --out DIR`: the design-space report for one scene (DESIGN §1, §2.6):
// frame rate, stall breakdown, traffic and SRAM for every preset in configs/memory/ and for the
// one-mechanism-off variants of the paper's design (no prefetch, blocking cache, no post-caches,
// 1 vs 2 pipelines, segments), each as a ratio to the full design; sweeps of the bank count, the
// RDRAM latency and the sub-cube edge n (re-recording the scene with tracegen when n differs from
// the trace's). Writes report.md, CSV and JSON beside PNG plots (gnuplot).
#pragma once
#include <string>
#include <vector>

namespace volmem::analysis {

struct ReportOptions {
  std::string trace, out;
  std::string presets_dir;            // default: the built-in presets (configs/memory, embedded)
  std::string fidelity = "timing";
  unsigned jobs = 0;                  // 0 = all cores
  uint32_t segment_rows = 32;         // the "segments" variant
  std::vector<uint32_t> bank_counts = {2, 3, 4, 6};
  std::vector<double> latencies_ns = {30, 60, 120, 240, 480, 960};
  std::vector<uint32_t> subcube_edges = {2, 4, 8};
  bool sweeps = true;
  bool quiet = false;
  // Make again the results of an earlier report in `out` that were made with other inputs (another
  // trace, config, fidelity or volmem), instead of refusing. Results made with the same inputs are
  // always reused (an interrupted report resumes).
  bool force = false;
};

// Returns the exit status (0, or 2 when the full design itself could not be replayed).
int write_design_space_report(const ReportOptions& o);

}  // namespace volmem::analysis
