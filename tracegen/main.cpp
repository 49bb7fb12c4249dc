// tracegen: renders a volume along a camera path and records its memory accesses (DESIGN §2.1, §3).
// A small table of subcommands, each registered from its own file.
#include <CLI/CLI.hpp>

#include "cli_main.h"
#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"tracegen: render a volume along a camera path and record sub-cube and voxel access traces"};
  app.require_subcommand(1);
  using Register = void (*)(CLI::App&);
  const Register commands[] = {
      volmem::tracegen::register_record_command,
      volmem::tracegen::register_render_command,
      volmem::tracegen::register_info_command,
      register_export_command,
  };
  for (Register r : commands) r(app);
  return volmem::run_cli(app, argc, argv, [] { return 0; });
}
