// tracegen subcommands. Each lives in its own file and registers itself on the top-level app: it adds a
// CLI11 subcommand whose callback does the work and throws volmem::Error on bad input (run_cli turns
// that into one error line and exit status 2).
#pragma once
#include <CLI/CLI.hpp>

namespace volmem::tracegen {

void register_record_command(CLI::App& app);  // record_cmd.cpp
void register_render_command(CLI::App& app);  // render_cmd.cpp
void register_info_command(CLI::App& app);    // info_cmd.cpp

}  // namespace volmem::tracegen

// export_cmd.cpp (the interop module's trace export).
void register_export_command(CLI::App& app);
