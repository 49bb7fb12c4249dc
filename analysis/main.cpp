// analysis CLI: design-space studies on replay reports (DESIGN §1, §2.4). A small table of
// subcommands, each registered from its own *_cmd.cpp; --help lists them in this order.
#include <CLI/CLI.hpp>

#include "cli_main.h"
#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"volmem analysis: compare reports for CI, sweeps, SRAM sizing, bank bounds, design-space reports"};
  app.require_subcommand(1);
  using Register = void (*)(CLI::App&);
  namespace a = volmem::analysis;
  const Register commands[] = {
      a::register_compare_command, a::register_sweep_command,   a::register_bank_bound_command,
      a::register_sram_command,    a::register_report_command,  a::register_profile_command,
      a::register_fidelity_command,
  };
  for (Register r : commands) r(app);
  return volmem::run_cli(app, argc, argv, [&] { return volmem::analysis::run_selected_command(app); });
}
