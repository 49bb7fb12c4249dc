// `analysis fidelity TRACE`: flags (levels, frame range, outputs) for the study of fidelity.h.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "fidelity.h"
#include "frame_range.h"
#include "json_io.h"
#include "output_file.h"
#include "status.h"

namespace volmem::analysis {

void register_fidelity_command(CLI::App& app) {
  struct Options {
    std::string trace, config, json, markdown, frames, levels = "data,timing,subcube,analytic";
    std::vector<std::string> overrides, set_files;
    unsigned threads = 0;
    bool quiet = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "fidelity", "Speed versus accuracy: run all fidelity levels on one trace and report each level's wall time, "
                  "speed-up over data and error against data in cycles, fps and each stall cause.");
  sub->add_option("trace", opt->trace, "trace file (tracegen record)")->required();
  sub->add_option("--config", opt->config, "memory config: a text-format file or a built-in preset name (paper, ...)")
      ->required();
  sub->add_option("--set", opt->overrides,
                  "override one config field, e.g. --set cache.banks=4 (repeatable; applied after --set-file)");
  sub->add_option("--set-file", opt->set_files,
                  "overrides file: a partial config in text format, one --set per field (repeatable; default none)");
  sub->add_option("--frames", opt->frames, "replay frames A:B only (default all)");
  sub->add_option("--levels", opt->levels, "comma-separated levels; the first is the reference (default data,timing,subcube,analytic)");
  sub->add_option("--threads", opt->threads, "frames replayed in parallel (default 0 = all cores)");
  sub->add_option("--json", opt->json, "write the study as JSON (- = stdout; the table then goes to stderr)");
  sub->add_option("--markdown", opt->markdown, "write the tables as Markdown (- = stdout; the table then goes to stderr)");
  sub->add_flag("--quiet", opt->quiet, "no table on stdout");
  volmem::analysis::set_command_action(sub, [opt] {
    using namespace volmem;
    pb::MemoryConfig config = replay::load_memory_config(opt->config, replay::with_set_files(opt->set_files, opt->overrides));
    std::vector<replay::Fidelity> levels;
    std::string rest = opt->levels;
    while (!rest.empty()) {
      size_t comma = rest.find(',');
      levels.push_back(replay::parse_fidelity(rest.substr(0, comma)));
      rest = comma == std::string::npos ? "" : rest.substr(comma + 1);
    }
    if (levels.empty()) throw Error("", "--levels", "no fidelity level given");
    FrameRange frames;
    if (!opt->frames.empty()) frames = parse_frame_range(opt->frames);
    if (opt->json == "-" && opt->markdown == "-") throw Error("", "--json - --markdown -", "only one of them can go to stdout");
    TraceReader trace(opt->trace);
    auto results = analysis::run_fidelity_study(trace, config, frames.first, frames.end, opt->threads, levels);
    const std::string name = config.name().empty() ? opt->config : config.name();
    const bool json_stdout = !opt->json.empty() && output_is_stdout(opt->json);
    const bool md_stdout = !opt->markdown.empty() && output_is_stdout(opt->markdown);
    if (!opt->quiet) {
      FILE* table = json_stdout || md_stdout ? stderr : stdout;
      std::fprintf(table, "fidelity study: %s, config %s, reference level %s\n", opt->trace.c_str(), name.c_str(),
                   replay::fidelity_name(levels.front()));
      std::fputs(analysis::fidelity_table_text(results, false).c_str(), table);
    }
    if (!opt->json.empty()) write_file_atomically(opt->json, analysis::fidelity_json(results, opt->trace, name));
    if (!opt->markdown.empty()) write_file_atomically(opt->markdown, analysis::fidelity_table_text(results, true));
    return 0;
  });
}

}  // namespace volmem::analysis
