// `analysis sram`: flags, the printed table and the files of --out (the cost model: sram.h).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "sram.h"

namespace volmem::analysis {

void register_sram_command(CLI::App& app) {
  struct Options {
    SramOptions sram;
    std::string out;
    bool analytic_only = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "sram", "SRAM of the cache banks, the mapping table and their total against the sub-cube edge n, with "
              "bank sizes from the analytic bound N^2*4n and from the simulated bank-bound under both criteria "
              "(two-banks, one-bank); minimum marked");
  sub->add_option("--volume-edge", opt->sram.volume_edge, "N, the volume edge in voxels")->required();
  sub->add_option("--subcube-edge,--n", opt->sram.n, "sub-cube edges to evaluate")->delimiter(',')->capture_default_str();
  sub->add_option("--banks", opt->sram.banks, "B banks per unit")->capture_default_str();
  sub->add_flag("--analytic-only", opt->analytic_only, "skip the bank-bound simulation");
  sub->add_option("--max-subcubes-per-axis", opt->sram.max_subcubes_per_axis,
                  "run bank-bound at edge min(N, this*n) and scale its ratio to N")->capture_default_str();
  sub->add_option("--directions", opt->sram.directions, "extra Fibonacci directions for bank-bound")->capture_default_str();
  sub->add_option("--out", opt->out,
                  "write sram.txt (the table), sram.csv, sram.json, sram.gp and sram.png (gnuplot) here; the "
                  "generated files name each other relative to this directory; without it only the table is printed");
  set_command_action(sub, [opt] {
    opt->sram.simulate = !opt->analytic_only;
    std::vector<SramRow> rows = sram_curve(opt->sram);
    const std::string text = format_sram_text(opt->sram, rows);
    std::fputs(text.c_str(), stdout);
    if (opt->out.empty()) {
      std::printf("(no --out: CSV, JSON and plot not written)\n");
      return 0;
    }
    const bool plotted = write_sram_files(opt->out, opt->sram, rows, text);
    std::printf("wrote %s: sram.txt, sram.csv, sram.json%s\n", opt->out.c_str(), plotted ? ", sram.png" : " (plot skipped)");
    return 0;
  });
}

}  // namespace volmem::analysis
