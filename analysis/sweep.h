// `analysis sweep` / `analysis collect`: a cross product of memory-config values replayed in
// parallel on the local cores (in-process, one replay thread per job), one report per point under
// DIR/points/<name>.json (written atomically, so a point is finished iff its report exists complete),
// and a summary (summary.csv, summary.json). `--emit-jobs` prints one `replay run` command per
// unfinished point instead, for GNU parallel or a Slurm array; `collect` merges afterwards.
#pragma once
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "memory.pb.h"
#include "replay_inputs.h"  // trace_fingerprint
#include "report.pb.h"

namespace volmem::analysis {

// One "--vary FIELD=V1,V2,..." axis.
struct SweepAxis {
  std::string field;
  std::vector<std::string> values;
};
SweepAxis parse_vary(const std::string& arg);  // throws volmem::Error naming the flag

struct SweepPoint {
  std::string name;                                      // file-name safe, unique
  std::vector<std::pair<std::string, std::string>> assignments;  // field, value (one per axis)
  std::vector<std::string> overrides() const;            // "field=value" in axis order
};

// The cross product, first axis slowest.
std::vector<SweepPoint> expand_sweep(const std::vector<SweepAxis>& axes);

struct SweepSpec {
  std::string trace, config, fidelity = "timing";
  std::vector<std::string> fixed_overrides;  // --set, applied before the varied fields
  std::vector<SweepAxis> axes;
  // What the trace file is (trace_fingerprint), recorded in the manifest so that a directory of
  // points made from another recording under the same name is never reused; "" = not known.
  std::string trace_identity;
  bool force = false;  // replay finished points whose recorded inputs differ instead of refusing
};


// Why a finished point's report cannot stand for this sweep, "" when it can: it names the first
// recorded input that differs: the trace, the effective config (the config file's content with
// --set and the point's values applied, defaults filled), the fidelity or the tool version.
std::string point_inputs_differ(const SweepSpec& spec, const SweepPoint& p, const pb::ReplayReport& report);

// The manifest DIR/sweep.txt records the spec so that `collect` knows the points and columns.
void write_sweep_manifest(const std::string& dir, const SweepSpec& spec);
SweepSpec read_sweep_manifest(const std::string& dir);

std::string point_report_path(const std::string& dir, const SweepPoint& p);
// True iff the point's report exists and reads back as a complete replay report.
bool point_finished(const std::string& dir, const SweepPoint& p);
// Removes leftover temporary files of interrupted writes under DIR/points; returns how many.
size_t remove_stale_temp_files(const std::string& dir);

// Runs one point and returns its report. The default runs replay::run_replay in-process.
using PointRunner = std::function<pb::ReplayReport(const SweepSpec&, const SweepPoint&)>;
PointRunner in_process_runner();

struct FinishedPoint {
  SweepPoint point;
  pb::ReplayReport report;
};
struct CollectOutcome {
  size_t present = 0;
  std::vector<std::string> missing;     // point names without a finished report
  std::vector<FinishedPoint> finished;  // in sweep order
  std::vector<std::string> plots;       // PNGs asked of gnuplot (sweep_plot.h), relative to DIR
};

struct SweepOutcome {
  size_t points = 0, skipped = 0, ran = 0;
  size_t replaced = 0;  // finished points replayed again because their inputs differed (--force)
  std::vector<std::string> failures;  // "name: error"
  CollectOutcome collected;           // the summary written at the end
};
// Runs the unfinished points with `jobs` workers (0 = all cores), writes each report atomically,
// then the summary. Validates the config and overrides of every point before running any.
SweepOutcome run_sweep(const SweepSpec& spec, const std::string& dir, unsigned jobs, const PointRunner& runner,
                       bool quiet);

// One shell command per unfinished point (replay CLI), quoted for sh.
std::vector<std::string> emit_jobs(const SweepSpec& spec, const std::string& dir, const std::string& replay_bin);

// Throws volmem::Error when a finished point report of DIR was not made with the inputs of DIR's
// manifest (point_inputs_differ) or the trace file changed since the manifest was written, so that
// `collect` never merges a stale point into a summary.
void refuse_points_made_otherwise(const std::string& dir, SweepSpec spec);
// Reads every finished point report and writes DIR/summary.csv and DIR/summary.json, and the plots
// of each varied field (sweep_plot.h).
CollectOutcome collect_sweep(const std::string& dir, const SweepSpec& spec);

// Summary columns shared with `analysis report`: one row of figures per report.
std::vector<std::string> summary_metric_columns();
std::vector<std::string> summary_metric_values(const pb::ReplayReport& r);

}  // namespace volmem::analysis
