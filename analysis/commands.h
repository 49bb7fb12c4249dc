// The analysis CLI is a small table of subcommands. Each lives in its own file and registers itself
// with a function `void register_<name>_command(CLI::App&)` called from main.cpp. A subcommand's
// action runs after parsing (inside run_cli, so volmem::Error becomes "error: ..." and exit 2).
#pragma once
#include <functional>

#include <CLI/CLI.hpp>

namespace volmem::analysis {

// What a subcommand does once its flags are parsed; returns the process exit status.
using CommandAction = std::function<int()>;

// Remembers `action` for subcommand `sub`; run_selected_command runs the one the user chose.
void set_command_action(CLI::App* sub, CommandAction action);
int run_selected_command(const CLI::App& app);

}  // namespace volmem::analysis

// One line per subcommand (definitions in the file of the same name).
void register_compare_command(CLI::App& app);
void register_sweep_command(CLI::App& app);    // also registers "collect"
void register_bank_bound_command(CLI::App& app);
void register_sram_command(CLI::App& app);
void register_report_command(CLI::App& app);
void register_profile_command(CLI::App& app);
