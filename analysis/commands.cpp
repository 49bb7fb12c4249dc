#include "commands.h"

#include <cstdio>
#include <map>

namespace volmem::analysis {
namespace {
std::map<const CLI::App*, CommandAction>& actions() {
  static std::map<const CLI::App*, CommandAction> table;
  return table;
}
}  // namespace

void set_command_action(CLI::App* sub, CommandAction action) { actions()[sub] = std::move(action); }

int run_selected_command(const CLI::App& app) {
  for (const CLI::App* sub : app.get_subcommands()) {
    auto it = actions().find(sub);
    if (it != actions().end()) return it->second();
  }
  std::fprintf(stderr, "error: no subcommand given (see --help)\n");
  return 2;
}

}  // namespace volmem::analysis
