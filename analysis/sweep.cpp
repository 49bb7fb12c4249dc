#include "sweep.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "compare.h"
#include "format_util.h"
#include "json_io.h"
#include "json_writer.h"
#include "output_file.h"
#include "parallel_for.h"
#include "replay_inputs.h"
#include "sweep_plot.h"
#include "replay.h"
#include "report_text.h"
#include "status.h"
#include "trace_io.h"

namespace fs = std::filesystem;

namespace volmem::analysis {
namespace {

std::string file_safe(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-') ? c : '_';
  return out;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::string points_dir(const std::string& dir) { return (fs::path(dir) / "points").string(); }

}  // namespace

SweepAxis parse_vary(const std::string& arg) {
  const std::string where = "--vary " + arg;
  auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == arg.size())
    throw Error("", where, "expected FIELD=V1,V2,... e.g. cache.banks=2,3,4");
  SweepAxis a{arg.substr(0, eq), split(arg.substr(eq + 1), ',')};
  for (const std::string& v : a.values)
    if (v.empty()) throw Error("", where, "empty value in the list");
  // a field must not vary twice: the second would silently win
  return a;
}

std::vector<std::string> SweepPoint::overrides() const {
  std::vector<std::string> o;
  for (const auto& [f, v] : assignments) o.push_back(f + "=" + v);
  return o;
}

std::vector<SweepPoint> expand_sweep(const std::vector<SweepAxis>& axes) {
  std::vector<SweepPoint> points(1);
  for (const SweepAxis& a : axes) {
    std::vector<SweepPoint> next;
    for (const SweepPoint& p : points)
      for (const std::string& v : a.values) {
        SweepPoint q = p;
        q.assignments.emplace_back(a.field, v);
        q.name += (q.name.empty() ? "" : "__") + file_safe(a.field) + "-" + file_safe(v);
        next.push_back(q);
      }
    points = std::move(next);
  }
  if (axes.empty()) points[0].name = "base";
  return points;
}

void write_sweep_manifest(const std::string& dir, const SweepSpec& spec) {
  std::string s = "# analysis sweep manifest: one field per line (tab separated)\n";
  s += "trace\t" + spec.trace + "\nconfig\t" + spec.config + "\nfidelity\t" + spec.fidelity + "\n";
  if (!spec.trace_identity.empty()) s += "trace_identity\t" + spec.trace_identity + "\n";
  for (const std::string& o : spec.fixed_overrides) s += "set\t" + o + "\n";
  for (const SweepAxis& a : spec.axes) {
    s += "vary\t" + a.field + "=";
    for (size_t i = 0; i < a.values.size(); ++i) s += (i ? "," : "") + a.values[i];
    s += "\n";
  }
  create_output_directory(dir);
  write_file_atomically((fs::path(dir) / "sweep.txt").string(), s);
}

SweepSpec read_sweep_manifest(const std::string& dir) {
  const std::string path = (fs::path(dir) / "sweep.txt").string();
  if (fs::is_directory(path)) throw Error(path, "", "is a directory, not a sweep manifest");
  std::ifstream in(path);
  if (!in) throw Error(path, "", "no sweep manifest here (not a directory written by analysis sweep)");
  SweepSpec spec;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty() || line[0] == '#') continue;
    auto tab = line.find('\t');
    if (tab == std::string::npos) throw Error(path, "line " + std::to_string(number), "expected KEY<tab>VALUE");
    std::string key = line.substr(0, tab), value = line.substr(tab + 1);
    if (key == "trace") spec.trace = value;
    else if (key == "config") spec.config = value;
    else if (key == "fidelity") spec.fidelity = value;
    else if (key == "trace_identity") spec.trace_identity = value;
    else if (key == "set") spec.fixed_overrides.push_back(value);
    else if (key == "vary") spec.axes.push_back(parse_vary(value));
    else throw Error(path, "line " + std::to_string(number), "unknown key '" + key + "'");
  }
  if (spec.trace.empty() || spec.config.empty() || spec.axes.empty())
    throw Error(path, "", "incomplete sweep manifest: it needs trace, config and vary lines");
  return spec;
}

std::string point_report_path(const std::string& dir, const SweepPoint& p) {
  return (fs::path(points_dir(dir)) / (p.name + ".json")).string();
}

bool point_finished(const std::string& dir, const SweepPoint& p) {
  const std::string path = point_report_path(dir, p);
  if (!fs::is_regular_file(path)) return false;
  try {
    load_report(path);
    return true;
  } catch (const Error&) {
    return false;  // damaged (e.g. written by something that is not atomic): run it again
  }
}

namespace {
// --set first, then the point's values (later assignments win).
std::vector<std::string> point_overrides(const SweepSpec& spec, const SweepPoint& p) {
  std::vector<std::string> overrides = spec.fixed_overrides;
  for (const std::string& o : p.overrides()) overrides.push_back(o);
  return overrides;
}
}  // namespace

std::string point_inputs_differ(const SweepSpec& spec, const SweepPoint& p, const pb::ReplayReport& report) {
  if (report.trace() != spec.trace) return "trace '" + report.trace() + "', now '" + spec.trace + "'";
  return replay_inputs_differ(report, {spec.config, point_overrides(spec, p), spec.fidelity});
}

size_t remove_stale_temp_files(const std::string& dir) {
  size_t removed = 0;
  if (!fs::is_directory(points_dir(dir))) return 0;
  for (const auto& e : fs::directory_iterator(points_dir(dir))) {
    const std::string name = e.path().filename().string();
    if (name.find(".json.tmp") != std::string::npos) {
      std::error_code ec;
      if (fs::remove(e.path(), ec)) ++removed;
    }
  }
  return removed;
}

PointRunner in_process_runner() {
  // One reader per trace, shared by the workers (TraceReader::read_frame is thread-safe).
  auto reader = std::make_shared<std::unique_ptr<TraceReader>>();
  auto once = std::make_shared<std::once_flag>();
  return [reader, once](const SweepSpec& spec, const SweepPoint& p) {
    std::call_once(*once, [&] { *reader = std::make_unique<TraceReader>(spec.trace); });
    pb::MemoryConfig config = replay::load_memory_config(spec.config, point_overrides(spec, p));
    replay::ReplayOptions options;
    options.fidelity = replay::parse_fidelity(spec.fidelity);
    options.threads = 1;  // the sweep's jobs are the parallelism
    return replay::run_replay(**reader, config, options);
  };
}

std::vector<std::string> summary_metric_columns() {
  pb::ReplayReport probe;
  probe.mutable_image();
  std::vector<std::string> cols;
  for (const MetricValue& m : report_metrics(probe)) cols.push_back(m.name);
  cols.push_back("frame_seconds");
  cols.push_back("fidelity");
  return cols;
}

std::vector<std::string> summary_metric_values(const pb::ReplayReport& r) {
  std::vector<std::string> vals;
  std::vector<MetricValue> have = report_metrics(r);
  for (const std::string& c : summary_metric_columns()) {
    if (c == "frame_seconds") {
      vals.push_back(format_number(r.totals().frame_seconds(), 9));
      continue;
    }
    if (c == "fidelity") {
      vals.push_back(r.fidelity());
      continue;
    }
    std::string v;  // empty: the report has no such figure (e.g. no image at timing fidelity)
    for (const MetricValue& m : have)
      if (m.name == c) v = format_number(m.value, 9);
    vals.push_back(v);
  }
  return vals;
}

namespace {

void check_points(const SweepSpec& spec, const std::vector<SweepPoint>& points) {
  for (size_t i = 0; i < spec.axes.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (spec.axes[i].field == spec.axes[j].field)
        throw Error("", "--vary " + spec.axes[i].field, "the field is varied twice");
  // every point's config must load and validate before any replay starts
  for (const SweepPoint& p : points) replay::load_memory_config(spec.config, point_overrides(spec, p));
  replay::parse_fidelity(spec.fidelity);
}

// The points still to run. A finished point is reused only if its report's recorded inputs match
// this sweep (point_inputs_differ) and the manifest's trace identity is this trace's; otherwise the
// sweep refuses before touching the directory, or with --force replays those points too.
struct PointPlan {
  std::vector<const SweepPoint*> todo;
  size_t reused = 0, replaced = 0;
};
PointPlan plan_points(const SweepSpec& spec, const std::string& dir, const std::vector<SweepPoint>& points,
                      const std::string& remedy = "replay them") {
  std::string trace_changed;
  if (fs::exists(fs::path(dir) / "sweep.txt")) {
    std::string old_identity;
    try {
      old_identity = read_sweep_manifest(dir).trace_identity;
    } catch (const Error&) {
      // an unreadable manifest is rewritten below; the points themselves still say what they were
    }
    if (!old_identity.empty() && !spec.trace_identity.empty() && old_identity != spec.trace_identity)
      trace_changed = "the trace file changed (" + old_identity + ", now " + spec.trace_identity + ")";
  }
  PointPlan plan;
  std::vector<std::string> stale;
  for (const SweepPoint& p : points) {
    if (!point_finished(dir, p)) {
      plan.todo.push_back(&p);
      continue;
    }
    const std::string why =
        trace_changed.empty() ? point_inputs_differ(spec, p, load_report(point_report_path(dir, p))) : trace_changed;
    if (why.empty()) {
      ++plan.reused;
    } else {
      stale.push_back(p.name + ": " + why);
      plan.todo.push_back(&p);
    }
  }
  plan.replaced = stale.size();
  if (!stale.empty() && !spec.force) refuse_stale_results(dir, "finished point(s)", stale, remedy);
  return plan;
}

}  // namespace

void refuse_points_made_otherwise(const std::string& dir, SweepSpec spec) {
  // the manifest's identity against the trace file as it is now; a trace that is not here (e.g. the
  // jobs ran elsewhere on shared storage) leaves only the reports' own recorded inputs to check
  spec.trace_identity = fs::is_regular_file(spec.trace) ? trace_fingerprint(spec.trace) : "";
  spec.force = false;
  plan_points(spec, dir, expand_sweep(spec.axes),
              "replay them again with 'analysis sweep ... --force' before collecting");
}

CollectOutcome collect_sweep(const std::string& dir, const SweepSpec& spec) {
  CollectOutcome out;
  TextTable t;
  t.header = {"point"};
  for (const SweepAxis& a : spec.axes) t.header.push_back(a.field);
  for (const std::string& c : summary_metric_columns()) t.header.push_back(c);
  JsonWriter json;
  json.begin_array();
  for (const SweepPoint& p : expand_sweep(spec.axes)) {
    if (!point_finished(dir, p)) {
      out.missing.push_back(p.name);
      continue;
    }
    pb::ReplayReport r = load_report(point_report_path(dir, p));
    std::vector<std::string> row = {p.name};
    for (const auto& [f, v] : p.assignments) row.push_back(v);
    for (const std::string& v : summary_metric_values(r)) row.push_back(v);
    json.line(2).begin_object().key("point").string(p.name).key("report").string("points/" + p.name + ".json");
    json.key("set").begin_object();
    for (const auto& [field, value] : p.assignments) json.key(field).string(value);
    json.end_object().key("metrics").begin_object();
    std::vector<std::string> cols = summary_metric_columns();
    std::vector<std::string> vals = summary_metric_values(r);
    for (size_t i = 0; i < cols.size(); ++i) {
      if (vals[i].empty()) continue;
      json.key(cols[i]);
      if (cols[i] == "fidelity") json.string(vals[i]);
      else json.number_text(vals[i]);
    }
    json.end_object().end_object();
    t.rows.push_back(row);
    ++out.present;
    out.finished.push_back({p, std::move(r)});
  }
  json.line(0).end_array();
  write_file_atomically((fs::path(dir) / "summary.csv").string(), t.to_csv());
  write_file_atomically((fs::path(dir) / "summary.json").string(), json.text() + "\n");
  out.plots = plot_sweep_axes(dir, spec, out.finished);
  return out;
}

SweepOutcome run_sweep(const SweepSpec& spec, const std::string& dir, unsigned jobs, const PointRunner& runner,
                       bool quiet) {
  std::vector<SweepPoint> points = expand_sweep(spec.axes);
  check_points(spec, points);
  create_output_directory(points_dir(dir));
  const DirectoryLock lock(dir);  // a second sweep into the same directory fails here (output_file.h)
  const PointPlan plan = plan_points(spec, dir, points);
  write_sweep_manifest(dir, spec);
  size_t stale = remove_stale_temp_files(dir);
  if (stale && !quiet) std::fprintf(stderr, "sweep: removed %zu leftover temporary file(s)\n", stale);
  SweepOutcome out;
  out.points = points.size();
  out.skipped = plan.reused;
  out.replaced = plan.replaced;
  const std::vector<const SweepPoint*>& todo = plan.todo;
  if (!quiet && out.skipped)
    std::fprintf(stderr, "sweep: %zu of %zu points already finished with these inputs, resuming\n", out.skipped,
                 out.points);
  if (!quiet && out.replaced)
    std::fprintf(stderr, "sweep: --force: replaying %zu finished point(s) whose inputs differ\n", out.replaced);
  std::mutex mu;
  parallel_for(todo.size(), jobs, [&](size_t i) {
    const SweepPoint& p = *todo[i];
    try {
      pb::ReplayReport r = runner(spec, p);
      write_json_file(point_report_path(dir, p), r);  // temporary name + rename
      std::lock_guard<std::mutex> lock(mu);
      ++out.ran;
      if (!quiet)
        std::fprintf(stderr, "sweep: [%zu/%zu] %s: %s cycles, %s fps\n", out.ran + out.skipped, out.points,
                     p.name.c_str(), format_number(double(r.totals().cycles())).c_str(),
                     format_number(r.totals().fps(), 4).c_str());
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mu);
      out.failures.push_back(p.name + ": " + e.what());
    }
  });
  out.collected = collect_sweep(dir, spec);
  return out;
}

std::vector<std::string> emit_jobs(const SweepSpec& spec, const std::string& dir, const std::string& replay_bin) {
  std::vector<SweepPoint> points = expand_sweep(spec.axes);
  check_points(spec, points);
  create_output_directory(points_dir(dir));
  const DirectoryLock lock(dir);
  const PointPlan plan = plan_points(spec, dir, points);
  write_sweep_manifest(dir, spec);
  std::vector<std::string> lines;
  for (const SweepPoint* todo : plan.todo) {
    const SweepPoint& p = *todo;
    std::string cmd = shell_quote(replay_bin) + " run " + shell_quote(spec.trace) + " --config " + shell_quote(spec.config);
    for (const std::string& o : spec.fixed_overrides) cmd += " --set " + shell_quote(o);
    for (const std::string& o : p.overrides()) cmd += " --set " + shell_quote(o);
    cmd += " --fidelity " + shell_quote(spec.fidelity) + " --report " + shell_quote(point_report_path(dir, p)) + " --quiet";
    lines.push_back(cmd);
  }
  return lines;
}

}  // namespace volmem::analysis
