// The analysis CLI, in tracegen's pattern: a table of subcommands in main.cpp, each registered from
// its own *_cmd.cpp, which parses the flags into the library's option structs (volmem_analysis knows
// nothing of CLI11). A subcommand's action runs after parsing (inside run_cli, so volmem::Error becomes
// "error: ..." and exit 2) and returns the exit status, which a CLI11 callback cannot.
#pragma once
#include <functional>

#include <CLI/CLI.hpp>

namespace volmem::analysis {

// What a subcommand does once its flags are parsed; returns the process exit status.
using CommandAction = std::function<int()>;

// Remembers `action` for subcommand `sub`; run_selected_command runs the one the user chose.
void set_command_action(CLI::App* sub, CommandAction action);
int run_selected_command(const CLI::App& app);

void register_compare_command(CLI::App& app);     // compare_cmd.cpp
void register_sweep_command(CLI::App& app);       // sweep_cmd.cpp, also registers "collect"
void register_bank_bound_command(CLI::App& app);  // bank_bound_cmd.cpp
void register_sram_command(CLI::App& app);        // sram_cmd.cpp
void register_report_command(CLI::App& app);      // report_cmd.cpp
void register_profile_command(CLI::App& app);     // profile_cmd.cpp
void register_fidelity_command(CLI::App& app);    // fidelity_cmd.cpp

}  // namespace volmem::analysis
