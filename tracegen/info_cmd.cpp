// `tracegen info TRACE [--json]`: describe a trace file (the container's describe_trace).
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "trace_info.h"

namespace volmem::tracegen {

void register_info_command(CLI::App& app) {
  struct State {
    std::string path;
    bool json = false;
  };
  auto st = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand("info", "describe a trace: versions, header, frames, bytes per sample per stream");
  cmd->add_option("trace", st->path, "trace file")->required();
  cmd->add_flag("--json", st->json, "one JSON object instead of text");
  cmd->callback([st] { std::fputs(describe_trace(st->path, st->json).c_str(), stdout); });
}

}  // namespace volmem::tracegen
