// `analysis bank-bound`: flags, the whole-slice run and the --segment-rows run, text or JSON out
// (the simulation: bank_bound.h).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bank_bound.h"
#include "commands.h"
#include "json_io.h"

namespace volmem::analysis {

void register_bank_bound_command(CLI::App& app) {
  struct Options {
    BankBoundOptions bb;
    std::vector<double> fov{0};
    std::vector<double> phases{0, 0.25, 0.5, 0.75};
    bool no_paper_phase = false;
    std::string json;
    std::string criterion = "two-banks";
  };
  auto opt = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "bank-bound", "Find by simulation the smallest cache bank for which every slice (and, with "
                    "--segment-rows, every segment) fits in two banks, over many view directions; "
                    "compare with the analytic bound N^2*4n (segments: 3n*N*S_z)");
  sub->add_option("--volume-edge", opt->bb.volume_edge, "N, the volume edge in voxels")->required();
  sub->add_option("--subcube-edge,--n", opt->bb.subcube_edge, "sub-cube edge n in object voxels (even)")->capture_default_str();
  sub->add_option("--directions", opt->bb.fibonacci_directions,
                  "K quasi-random (Fibonacci) directions on top of the axes, body and face diagonals")
      ->capture_default_str();
  sub->add_option("--segment-rows", opt->bb.segment_rows, "S_z: also find the bound for segments of S_z rows");
  sub->add_option("--perspective", opt->fov,
                  "fields of view in degrees to try (0 = orthographic), e.g. 0,30,60")
      ->delimiter(',')->capture_default_str();
  sub->add_option("--phases", opt->phases,
                  "slice phases to try per direction: the first slice this far (voxels, [0, 1)) beyond "
                  "the volume's nearest corner; 0 is tracegen's FIT framing and the synthetic scene")
      ->delimiter(',')->capture_default_str();
  sub->add_flag("--no-paper-phase", opt->no_paper_phase,
                "do not add each direction's PAPER-framing phase (slices centred on the volume centre)");
  sub->add_option("--eye-distance", opt->bb.eye_distance, "perspective eye distance from the centre, in volume edges")
      ->capture_default_str();
  sub->add_option("--banks", opt->bb.banks, "banks per unit, >= 2 (a work unit must fit in banks-1)")->capture_default_str();
  sub->add_option("--lookahead", opt->bb.lookahead,
                  "model the renderer closing the open bank, prefetcher L work units ahead (-1: banks "
                  "close only when full, DESIGN §2.4)")->capture_default_str();
  sub->add_option("--criterion", opt->criterion,
                  "two-banks: every work unit fits in banks-1 banks under the bank assignment; one-bank: "
                  "every work unit's whole Need set fits in one bank (the paper's criterion)")
      ->capture_default_str();
  sub->add_flag("--exhaustive", opt->bb.exhaustive, "try every bank size instead of a binary search");
  sub->add_option("--threads", opt->bb.threads, "views searched in parallel (0 = all cores)");
  sub->add_option("--json", opt->json, "also write the result as JSON to this file ('-' = stdout instead of the table)");
  set_command_action(sub, [opt] {
    BankBoundOptions whole = opt->bb;
    whole.criterion = parse_criterion(opt->criterion);
    whole.fov_deg = opt->fov;
    whole.slice_phases = opt->phases;
    whole.paper_phase = !opt->no_paper_phase;
    whole.segment_rows = 0;
    std::vector<BankBoundResult> results{find_bank_bound(whole)};
    if (opt->bb.segment_rows) {
      BankBoundOptions seg = whole;
      seg.segment_rows = opt->bb.segment_rows;
      results.push_back(find_bank_bound(seg));
    }
    std::string json = "[\n";
    for (size_t i = 0; i < results.size(); ++i) {
      json += (i ? ",\n" : "") + format_bank_bound_json(results[i]);
      if (opt->json != "-") std::fputs((std::string(i ? "\n" : "") + format_bank_bound_text(results[i])).c_str(), stdout);
    }
    json += "]\n";
    if (opt->json == "-") std::fputs(json.c_str(), stdout);
    else if (!opt->json.empty()) volmem::write_file_atomically(opt->json, json);
    return 0;
  });
}

}  // namespace volmem::analysis
