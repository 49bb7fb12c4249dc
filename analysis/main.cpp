// analysis CLI: design-space studies on replay reports (DESIGN §1, §2.4). Each subcommand registers
// itself from its own file; add a subcommand with one line below.
#include <CLI/CLI.hpp>

#include "cli_main.h"
#include "commands.h"
#include "fidelity.h"

int main(int argc, char** argv) {
  CLI::App app{"volmem analysis: compare reports for CI, sweeps, SRAM sizing, bank bounds, design-space reports"};
  app.require_subcommand(1);
  register_compare_command(app);
  register_sweep_command(app);
  register_bank_bound_command(app);
  register_sram_command(app);
  register_report_command(app);
  register_profile_command(app);
  register_fidelity_command(app);
  return volmem::run_cli(app, argc, argv, [&] { return volmem::analysis::run_selected_command(app); });
}
