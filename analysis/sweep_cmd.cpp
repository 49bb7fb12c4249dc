// `analysis sweep` and `analysis collect`: flags and progress lines (the sweep itself: sweep.h).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "output_file.h"
#include "replay.h"
#include "status.h"
#include "sweep.h"
#include "sweep_plot.h"
#include "trace_io.h"

namespace fs = std::filesystem;

namespace volmem::analysis {

namespace {

// The replay executable next to this one (same build), else "replay" from PATH.
std::string default_replay_bin() {
  std::error_code ec;
  fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    fs::path sibling = self.parent_path() / "replay";
    if (fs::exists(sibling)) return sibling.string();
  }
  return "replay";
}

// The trace, once, before any point: a bad trace is one error, not one per point. Done by the command,
// not by run_sweep/emit_jobs, whose runners decide how (and whether) they read the trace.
void check_sweep_trace(const SweepSpec& spec) {
  TraceReader(spec.trace).require_intact();
}

// The points as a table on stdout (at most 40 rows; summary.csv has them all) and the plots made.
void print_summary(const std::string& dir, const SweepSpec& spec, const CollectOutcome& o) {
  if (o.finished.empty()) return;
  std::printf("\n%s", sweep_table_text(spec, o.finished, 40).c_str());
  if (!o.plots.empty()) {
    std::string names;
    for (const std::string& p : o.plots)
      if (fs::exists(fs::path(dir) / p)) names += (names.empty() ? "" : ", ") + p;
    if (!names.empty()) std::printf("plots in %s: %s\n", dir.c_str(), names.c_str());
  }
}

}  // namespace

void register_sweep_command(CLI::App& app) {
  struct Options {
    SweepSpec spec;
    std::vector<std::string> vary, set_files;
    std::string out, replay_bin = default_replay_bin();
    unsigned jobs = 0;
    bool emit = false, quiet = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "sweep", "Replay the cross product of --vary values in parallel, one report per point in "
               "DIR/points/, summary in DIR/summary.csv and summary.json; resumes an interrupted sweep");
  sub->add_option("--trace", opt->spec.trace, "trace file (tracegen record)")->required();
  sub->add_option("--config", opt->spec.config, "memory config: a text-format file or a built-in preset name (paper, ...)")
      ->required();
  sub->add_option("--vary", opt->vary, "FIELD=V1,V2,... a config field (dotted path) and its values; repeatable")
      ->required();
  sub->add_option("--set", opt->spec.fixed_overrides,
                  "FIELD=VALUE fixed override for every point; repeatable (applied after --set-file)");
  sub->add_option("--set-file", opt->set_files,
                  "overrides file for every point: a partial config in text format, one --set per field it sets "
                  "(repeatable; default none)");
  sub->add_option("--fidelity", opt->spec.fidelity, "data | timing | subcube | analytic")->capture_default_str();
  sub->add_option("--threads,--jobs", opt->jobs, "points replayed at once (default 0 = all cores)");
  sub->add_option("--out", opt->out, "output directory")->required();
  sub->add_flag("--emit-jobs", opt->emit,
                "print one 'replay run' command per unfinished point (GNU parallel, Slurm array) and run "
                "nothing; merge afterwards with 'analysis collect DIR'");
  sub->add_option("--replay-bin", opt->replay_bin, "replay executable named by --emit-jobs")->capture_default_str();
  sub->add_flag("--quiet", opt->quiet, "no progress lines");
  sub->add_flag("--force", opt->spec.force,
                "replay finished points of DIR whose recorded inputs (trace, effective config, fidelity, tool "
                "version) differ from this sweep's; without it such a directory is refused");
  set_command_action(sub, [opt] {
    for (const std::string& v : opt->vary) opt->spec.axes.push_back(parse_vary(v));
    opt->spec.fixed_overrides = replay::with_set_files(opt->set_files, opt->spec.fixed_overrides);
    check_sweep_trace(opt->spec);
    opt->spec.trace_identity = trace_fingerprint(opt->spec.trace);
    if (opt->emit) {
      for (const std::string& line : emit_jobs(opt->spec, opt->out, opt->replay_bin)) std::printf("%s\n", line.c_str());
      return 0;
    }
    SweepOutcome o = run_sweep(opt->spec, opt->out, opt->jobs, in_process_runner(), opt->quiet);
    const std::string replaced = o.replaced ? " (" + std::to_string(o.replaced) + " replacing points made with other inputs)" : "";
    std::printf("sweep: %zu points: %zu ran%s, %zu already finished, %zu failed; summary in %s/summary.csv\n", o.points,
                o.ran, replaced.c_str(), o.skipped, o.failures.size(), opt->out.c_str());
    print_summary(opt->out, opt->spec, o.collected);
    for (const std::string& f : o.failures) std::fprintf(stderr, "error: %s\n", f.c_str());
    return o.failures.empty() ? 0 : volmem::kExitBadInput;
  });

  auto dir = std::make_shared<std::string>();
  CLI::App* col = app.add_subcommand(
      "collect", "Merge the point reports of a sweep directory (e.g. after --emit-jobs) into summary.csv/json");
  col->add_option("dir", *dir, "sweep output directory")->required();
  set_command_action(col, [dir] {
    SweepSpec spec = read_sweep_manifest(*dir);
    const volmem::DirectoryLock lock(*dir);
    refuse_points_made_otherwise(*dir, spec);
    CollectOutcome o = collect_sweep(*dir, spec);
    std::printf("collect: %zu point reports merged into %s/summary.csv and summary.json", o.present, dir->c_str());
    if (!o.missing.empty()) std::printf("; %zu not finished: %s%s", o.missing.size(), o.missing[0].c_str(), o.missing.size() > 1 ? ", ..." : "");
    std::printf("\n");
    print_summary(*dir, spec, o);
    if (o.present == 0) throw volmem::Error(*dir, "points/", "no finished point report to collect");
    return 0;
  });
}

}  // namespace volmem::analysis
