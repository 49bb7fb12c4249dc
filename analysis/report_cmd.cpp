// `analysis report --trace T --out DIR`: flags for write_design_space_report (report.h).
#include <cstdint>
#include <memory>
#include <sstream>

#include "commands.h"
#include "report.h"

namespace volmem::analysis {

void register_report_command(CLI::App& app) {
  auto opt = std::make_shared<ReportOptions>();
  CLI::App* sub = app.add_subcommand(
      "report", "Design-space report for one scene: presets, one-mechanism-off variants as ratios to the full "
                "design, sweeps of banks, RDRAM latency and n; report.md + CSV + JSON + PNG plots");
  sub->add_option("--trace", opt->trace, "trace of the scene")->required();
  sub->add_option("--out", opt->out, "output directory")->required();
  sub->add_option("--threads,--jobs", opt->jobs, "replays at once (default 0 = all cores)");
  sub->add_option("--fidelity", opt->fidelity, "data | timing | subcube | analytic")->capture_default_str();
  sub->add_option("--presets", opt->presets_dir, "directory of memory presets (*.pbtxt; default: the built-in presets, configs/memory)");
  sub->add_option("--segment-rows", opt->segment_rows, "S_z of the segments variant")->capture_default_str();
  // The sweeps' defaults stated from ReportOptions itself, so help and behaviour cannot differ.
  auto listed = [](const auto& values) {
    std::ostringstream o;
    for (size_t i = 0; i < values.size(); ++i) o << (i ? "," : "") << values[i];
    return o.str();
  };
  sub->add_option("--banks", opt->bank_counts, "bank counts to sweep (default " + listed(opt->bank_counts) + ")")
      ->delimiter(',');
  sub->add_option("--latencies", opt->latencies_ns,
                  "RDRAM request latencies (ns) to sweep (default " + listed(opt->latencies_ns) + ")")
      ->delimiter(',');
  sub->add_option("--subcube-edge,--n", opt->subcube_edges,
                  "sub-cube edges to sweep, re-recording the scene for each (default " + listed(opt->subcube_edges) +
                      ")")
      ->delimiter(',');
  sub->add_flag("--no-sweeps", [opt](int64_t) { opt->sweeps = false; }, "only presets and variants");
  sub->add_flag("--quiet", opt->quiet, "no progress lines");
  sub->add_flag("--force", opt->force,
                "make again the results in --out that an earlier report made with other inputs (default: refuse)");
  set_command_action(sub, [opt] { return write_design_space_report(*opt); });
}

}  // namespace volmem::analysis
