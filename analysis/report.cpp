#include "report.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "compare.h"
#include "format_util.h"
#include "json_io.h"
#include "json_writer.h"
#include "output_file.h"
#include "parallel_for.h"
#include "plot.h"
#include "recorder.h"
#include "replay_inputs.h"
#include "replay.h"
#include "trace_volume.h"
#include "stall_causes.h"
#include "status.h"
#include "text_config.h"
#include "trace_io.h"

namespace fs = std::filesystem;

namespace volmem::analysis {
namespace {

// One replay the report needs.
struct Run {
  std::string group;    // "preset", "variant", "banks", "latency", "n"
  std::string name;     // unique, file-name safe
  std::string label;    // shown in tables and plots
  std::string trace;
  std::string config;
  std::vector<std::string> overrides;
  double x = 0;         // sweep coordinate
  bool ok = false;
  std::string error;
  pb::ReplayReport report;
};

std::string report_path(const std::string& dir, const Run& r) {
  return (fs::path(dir) / "reports" / (r.name + ".json")).string();
}

using replay::kStallCauses;
constexpr int kCauses = int(kStallCauses.size());

uint64_t stall(const pb::ReplayReport& r, int cause) { return kStallCauses[size_t(cause)].of(r.totals().stall_cycles()); }


std::string pct(double part, double whole) { return whole > 0 ? format_number(100.0 * part / whole, 3) + "%" : "-"; }
std::string ratio(double a, double b) { return b > 0 ? format_number(a / b, 4) : "-"; }
std::string mib(uint64_t bytes) { return format_number(double(bytes) / (1 << 20), 4); }
std::string kib_bits(uint64_t bits) { return format_number(double(bits) / 8192, 6); }

// Why a run is slower: its largest stall cause and its share of the cycles.
std::string dominant_stall(const pb::ReplayReport& r) {
  int best = 0;
  for (int c = 1; c < kCauses; ++c)
    if (stall(r, c) > stall(r, best)) best = c;
  if (stall(r, best) == 0) return "no stalls";
  return std::string(kStallCauses[size_t(best)].name) + " " + pct(double(stall(r, best)), double(r.totals().cycles()));
}

// Replays every run whose report is not reused (Run::ok already set by plan_reuse).
void run_all(std::vector<Run>& runs, const std::string& dir, unsigned jobs, bool quiet, const std::string& fidelity) {
  create_output_directory((fs::path(dir) / "reports").string());
  std::map<std::string, std::shared_ptr<TraceReader>> readers;
  for (Run& r : runs)
    if (!r.ok && !readers.count(r.trace)) readers[r.trace] = std::make_shared<TraceReader>(r.trace);
  std::atomic<size_t> done{0};
  std::mutex mu;
  parallel_for(runs.size(), jobs, [&](size_t i) {
    Run& r = runs[i];
    const bool reused = r.ok;
    try {
      if (!reused) {
        pb::MemoryConfig config = replay::load_memory_config(r.config, r.overrides);
        replay::ReplayOptions options;
        options.fidelity = replay::parse_fidelity(fidelity);
        options.threads = 1;
        r.report = replay::run_replay(*readers[r.trace], config, options);
        write_json_file(report_path(dir, r), r.report);
      }
      r.ok = true;
    } catch (const std::exception& e) {
      r.error = e.what();
    }
    size_t d = ++done;
    if (!quiet) {
      std::lock_guard<std::mutex> lock(mu);
      std::fprintf(stderr, "report: [%zu/%zu] %s %s%s\n", d, runs.size(), r.name.c_str(),
                   r.ok ? (format_number(r.report.totals().fps(), 4) + " fps").c_str() : ("failed: " + r.error).c_str(),
                   reused ? " (reused: same inputs)" : "");
    }
  });
}

std::string edge_trace_path(const std::string& dir, uint32_t n) {
  return (fs::path(dir) / "traces" / ("n" + std::to_string(n) + ".trace")).string();
}

// Records the scene of `trace` again with sub-cube edge n (same volume, path, transfer, image size)
// into `out`, atomically (run_recording writes a temporary name and renames it on success).
void record_with_edge(const TraceReader& trace, uint32_t n, const std::string& out, const std::string& dir, bool quiet) {
  const pb::TraceHeader& h = trace.header();
  create_output_directory((fs::path(dir) / "traces").string());
  const std::string path_file = (fs::path(dir) / "traces" / "path.pbtxt").string();
  const std::string tf_file = (fs::path(dir) / "traces" / "transfer.pbtxt").string();
  write_file_atomically(path_file, to_text(h.path()));
  write_file_atomically(tf_file, to_text(h.transfer()));
  tracegen::RecordRequest req;
  req.volume_spec = recorded_volume_spec(h.volume());  // found from any directory (FORMAT.md §5 HEADER)
  req.path_spec = path_file;
  req.transfer_spec = tf_file;
  req.out = out;
  req.width = h.renderer().image_width();
  req.height = h.renderer().image_height();
  req.subcube_edge = n;
  req.threads = std::max(1u, std::thread::hardware_concurrency());
  req.record_subcubes = req.record_voxels = false;
  for (const std::string& level : h.levels()) {
    if (level == "subcube") req.record_subcubes = true;
    if (level == "voxel") req.record_voxels = true;
  }
  req.early_termination = h.renderer().early_termination();
  req.termination_alpha = h.renderer().termination_alpha();
  req.space_leaping = h.renderer().space_leaping();
  req.shadows = h.renderer().shadows();
  req.slice_spacing = h.renderer().slice_spacing();
  req.max_rear_spacing = h.renderer().max_rear_spacing();
  req.quiet = true;
  if (!quiet) std::fprintf(stderr, "report: recording the scene with n=%u into %s\n", n, out.c_str());
  tracegen::run_recording(req);
}

// DIR/traces/nN.trace.source: "<trace_fingerprint of the scene trace>, volmem <version>" that
// nN.trace was recorded from and by; written before recording, so a trace without one is not known.
std::string edge_trace_source(const std::string& scene_fingerprint) {
  return scene_fingerprint + ", volmem " + VOLMEM_VERSION;
}

// Why an edge trace recorded earlier cannot stand for the scene now, "" when it can.
std::string edge_trace_differs(const std::string& edge_trace, const std::string& scene_fingerprint) {
  std::ifstream in(edge_trace + ".source");
  std::string recorded;
  if (!std::getline(in, recorded)) return "the scene it was recorded from is not known (no " +
                                          fs::path(edge_trace).filename().string() + ".source)";
  if (recorded != edge_trace_source(scene_fingerprint))
    return "recorded from another trace of the scene or by another volmem (" + recorded + ", now " +
           edge_trace_source(scene_fingerprint) + ")";
  return "";
}

// DIR/reports/inputs.txt: "<run name>\t<trace_fingerprint of the trace it replayed>" per line, written
// before the replays start, so that a report of an interrupted run is reused only for the trace it
// was made from.
std::string inputs_path(const std::string& dir) { return (fs::path(dir) / "reports" / "inputs.txt").string(); }

std::map<std::string, std::string> read_recorded_inputs(const std::string& dir) {
  std::map<std::string, std::string> fingerprint_of;
  std::ifstream in(inputs_path(dir));
  std::string line;
  while (std::getline(in, line)) {
    const size_t tab = line.find('\t');
    if (tab != std::string::npos) fingerprint_of[line.substr(0, tab)] = line.substr(tab + 1);
  }
  return fingerprint_of;
}

std::vector<std::string> stall_ms_cells(const pb::ReplayReport& r) {
  std::vector<std::string> c;
  for (int k = 0; k < kCauses; ++k) c.push_back(format_number(ms_per_frame(r, double(stall(r, k))), 4));
  return c;
}

TextTable runs_table(const std::vector<const Run*>& runs, const Run* full) {
  TextTable t;
  t.header = {"config", "fps", "vs full", "frame ms", "compute ms"};
  for (const replay::StallCause& s : kStallCauses) t.header.push_back(std::string(s.name) + " ms");
  for (const char* h : {"dominant stall", "hazards", "RDRAM MiB", "fills", "main-cache reads", "post-cache hits",
                        "SRAM KiB"})
    t.header.push_back(h);
  for (const Run* r : runs) {
    if (!r->ok) {
      t.rows.push_back({r->label, "failed: " + r->error});
      continue;
    }
    const pb::ReplayReport& p = r->report;
    const pb::FrameStats& s = p.totals();
    const double stalls = double(replay::total_stalls(p.totals().stall_cycles()));
    std::vector<std::string> row = {r->label, format_number(s.fps(), 4),
                                    full && full->ok ? ratio(s.fps(), full->report.totals().fps()) : "-",
                                    format_number(ms_per_frame(p, double(s.cycles())), 4),
                                    format_number(ms_per_frame(p, double(s.cycles()) - stalls), 4)};
    for (const std::string& c : stall_ms_cells(p)) row.push_back(c);
    for (const std::string& c : {dominant_stall(p), format_number(double(s.hazards())), mib(s.rdram_bytes()),
                                 format_number(double(s.subcube_fills())), format_number(double(s.main_cache_reads())),
                                 format_number(double(s.post_cache_hits())), kib_bits(p.sram().total_bits())})
      row.push_back(c);
    t.rows.push_back(row);
  }
  return t;
}

// Effects of the one-mechanism-off variants relative to the full design, with the cause visible.
TextTable effects_table(const std::vector<const Run*>& runs, const Run& full) {
  TextTable t;
  t.header = {"variant", "fps / full", "cycles / full", "stall cycles added (by cause)", "RDRAM bytes / full",
              "main-cache reads / full", "post-cache hits / full", "hazards"};
  const pb::ReplayReport& f = full.report;
  for (const Run* r : runs) {
    if (!r->ok || r == &full) continue;
    const pb::ReplayReport& p = r->report;
    std::string added;
    for (int k = 0; k < kCauses; ++k) {
      double d = double(stall(p, k)) - double(stall(f, k));
      if (d != 0) added += (added.empty() ? "" : ", ") + std::string(kStallCauses[size_t(k)].name) + " " + (d > 0 ? "+" : "") +
                           pct(d, double(f.totals().cycles())) + "";
    }
    if (added.empty()) added = "none";
    t.rows.push_back({r->label, ratio(p.totals().fps(), f.totals().fps()),
                      ratio(double(p.totals().cycles()), double(f.totals().cycles())), added + " (of full cycles)",
                      ratio(double(p.totals().rdram_bytes()), double(f.totals().rdram_bytes())),
                      ratio(double(p.totals().main_cache_reads()), double(f.totals().main_cache_reads())),
                      ratio(double(p.totals().post_cache_hits()), double(f.totals().post_cache_hits())),
                      format_number(double(p.totals().hazards()))});
  }
  return t;
}

std::string runs_json(const std::vector<Run>& runs) {
  JsonWriter j;
  j.begin_array();
  for (const Run& r : runs) {
    j.line(2).begin_object().key("group").string(r.group).key("name").string(r.name).key("label").string(r.label);
    j.key("x").number(r.x, 9).key("ok").boolean(r.ok);
    if (r.ok)
      j.key("report").string("reports/" + r.name + ".json").key("fps").number(r.report.totals().fps(), 9)
          .key("cycles").integer(r.report.totals().cycles());
    j.end_object();
  }
  j.line(0).end_array();
  return j.text() + "\n";
}

void plot_breakdown(const std::string& dir, const std::vector<const Run*>& runs) {
  TextTable csv;
  csv.header = {"config", "compute_ms"};
  for (const replay::StallCause& s : kStallCauses) csv.header.push_back(std::string(s.name) + "_ms");
  for (const Run* r : runs) {
    if (!r->ok) continue;
    const pb::ReplayReport& p = r->report;
    const double stalls = double(replay::total_stalls(p.totals().stall_cycles()));
    std::vector<std::string> row = {r->label, format_number(ms_per_frame(p, double(p.totals().cycles()) - stalls), 6)};
    for (const std::string& c : stall_ms_cells(p)) row.push_back(c);
    csv.rows.push_back(row);
  }
  write_file_atomically(dir + "/breakdown.csv", csv.to_csv());
  // names inside the script are relative to the report directory, where gnuplot runs
  std::string gp = gnuplot_preamble("breakdown.png", 1100, 600) +
                   "set title 'Frame time by cause (stacked), per configuration'\n"
                   "set ylabel 'time per frame (ms)'\nset xlabel 'memory configuration'\n"
                   "set style data histograms\nset style histogram rowstacked\nset style fill solid 0.85 border -1\n"
                   "set boxwidth 0.7\nset xtics rotate by -35 left\nset yrange [0:*]\nset bmargin 9\n"
                   "plot 'breakdown.csv' skip 1 using 2:xtic(1) title 'compute (1 sample/cycle/pipeline)'";
  for (int k = 0; k < kCauses; ++k)
    gp += ", '' skip 1 using " + std::to_string(3 + k) + " title '" + kStallCauses[size_t(k)].title + "'";
  run_gnuplot(dir + "/breakdown.gp", gp + "\n", dir);
}

void plot_sweep(const std::string& dir, const std::string& stem, const std::vector<const Run*>& runs,
                const std::string& title, const std::string& xlabel, bool logx) {
  TextTable csv;
  csv.header = {"x", "fps", "frame_ms", "label"};
  for (const Run* r : runs)
    if (r->ok)
      csv.rows.push_back({format_number(r->x, 9), format_number(r->report.totals().fps(), 6),
                          format_number(ms_per_frame(r->report, double(r->report.totals().cycles())), 6), r->label});
  write_file_atomically(dir + "/" + stem + ".csv", csv.to_csv());
  if (csv.rows.empty()) return;
  std::string gp = gnuplot_preamble(stem + ".png") + "set title '" + title + "'\nset xlabel '" + xlabel +
                   "'\nset ylabel 'frame rate (frames/s)'\nset yrange [0:*]\n" + (logx ? "set logscale x 2\n" : "") +
                   "plot '" + stem + ".csv' skip 1 using 1:2 with linespoints lw 2 pt 7 title 'replayed fps'\n";
  run_gnuplot(dir + "/" + stem + ".gp", gp, dir);
}

std::vector<const Run*> group(const std::vector<Run>& runs, const std::string& g) {
  std::vector<const Run*> out;
  for (const Run& r : runs)
    if (r.group == g) out.push_back(&r);
  return out;
}

}  // namespace

// Results of an earlier report in DIR are reused only if made from the same inputs: an edge trace
// only if recorded from this scene trace by this volmem, a run's report only if replayed from the
// trace of the same fingerprint (inputs.txt) with the same effective config, fidelity and version.
// Anything else is refused before any work starts, or redone with --force. Sets Run::ok for the
// reports reused; records the edge traces still missing and writes inputs.txt for this run.
void plan_reuse(std::vector<Run>& runs, const std::string& scene_trace, const TraceReader& scene,
                const std::vector<std::pair<uint32_t, std::string>>& edge_traces, const std::string& dir,
                const ReportOptions& o) {
  const std::string scene_fingerprint = trace_fingerprint(scene_trace);
  std::vector<std::string> stale;
  std::vector<std::pair<uint32_t, std::string>> to_record;
  std::set<std::string> stale_traces;
  for (const auto& [n, path] : edge_traces) {
    if (!fs::is_regular_file(path)) {
      to_record.push_back({n, path});
      continue;
    }
    const std::string why = edge_trace_differs(path, scene_fingerprint);
    if (why.empty()) continue;
    stale.push_back("traces/" + fs::path(path).filename().string() + ": " + why);
    stale_traces.insert(path);
    to_record.push_back({n, path});
  }
  const std::map<std::string, std::string> recorded = read_recorded_inputs(dir);
  std::map<std::string, std::string> fingerprint_now;  // per trace path, of the traces present now
  fingerprint_now[scene_trace] = scene_fingerprint;
  std::vector<Run*> reusable;
  for (Run& r : runs) {
    const std::string path = report_path(dir, r);
    pb::ReplayReport old;
    if (!fs::is_regular_file(path) || !fs::is_regular_file(r.trace)) continue;
    try {
      old = load_report(path);
    } catch (const Error&) {
      continue;  // damaged (e.g. not written atomically by something else): replayed again
    }
    if (!fingerprint_now.count(r.trace)) fingerprint_now[r.trace] = trace_fingerprint(r.trace);
    std::string why;
    auto it = recorded.find(r.name);
    if (stale_traces.count(r.trace)) why = "its trace is recorded again";
    else if (it == recorded.end()) why = "the trace it replayed is not recorded in reports/inputs.txt";
    else if (it->second != fingerprint_now[r.trace])
      why = "replayed from another trace (" + it->second + ", now " + fingerprint_now[r.trace] + ")";
    else why = replay_inputs_differ(old, {r.config, r.overrides, o.fidelity});
    if (!why.empty()) {
      stale.push_back("reports/" + r.name + ".json: " + why);
      continue;
    }
    r.report = std::move(old);
    reusable.push_back(&r);
  }
  if (!stale.empty() && !o.force) refuse_stale_results(dir, "earlier result(s)", stale, "make them again");
  for (Run* r : reusable) r->ok = true;
  for (const auto& [n, path] : to_record) {
    fs::create_directories(fs::path(path).parent_path());
    write_file_atomically(path + ".source", edge_trace_source(scene_fingerprint) + "\n");
    record_with_edge(scene, n, path, dir, o.quiet);
    fingerprint_now[path] = trace_fingerprint(path);
  }
  std::string inputs;
  for (const Run& r : runs) {
    if (!fingerprint_now.count(r.trace)) fingerprint_now[r.trace] = trace_fingerprint(r.trace);
    inputs += r.name + "\t" + fingerprint_now[r.trace] + "\n";
  }
  fs::create_directories(fs::path(dir) / "reports");
  write_file_atomically(inputs_path(dir), inputs);
  if (!o.quiet && !reusable.empty())
    std::fprintf(stderr, "report: reusing %zu of %zu replays made earlier with the same inputs\n", reusable.size(),
                 runs.size());
  if (!o.quiet && !stale.empty())
    std::fprintf(stderr, "report: --force: making %zu earlier result(s) again\n", stale.size());
}

int write_design_space_report(const ReportOptions& o) {
  // The presets as (name, config spec): the built-in ones by name (embedded, so the report runs from any
  // directory and after install), or the .pbtxt files of --presets DIR.
  std::vector<std::pair<std::string, std::string>> presets;
  std::string paper = "paper";
  if (o.presets_dir.empty()) {
    for (const std::string& name : replay::memory_preset_names()) presets.emplace_back(name, name);
  } else {
    paper = o.presets_dir + "/paper.pbtxt";
    if (!fs::is_regular_file(paper)) throw Error(paper, "", "the full design (paper.pbtxt) is missing from the presets");
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(o.presets_dir))
      if (e.path().extension() == ".pbtxt") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) presets.emplace_back(f.stem().string(), f.string());
  }
  const DirectoryLock lock(o.out);  // one writer per report directory; creates it with its parents (output_file.h)
  const std::string dir = fs::absolute(o.out).string();
  TraceReader trace(o.trace);
  const uint32_t trace_n = trace.header().renderer().subcube_edge();

  std::vector<Run> runs;
  std::vector<std::pair<uint32_t, std::string>> edge_traces;  // (n, path) re-recorded for the n sweep
  auto add = [&](std::string g, std::string name, std::string label, std::string trace_path, std::string config,
                 std::vector<std::string> ov, double x = 0) {
    Run r;
    r.group = std::move(g);
    r.name = std::move(name);
    r.label = std::move(label);
    r.trace = std::move(trace_path);
    r.config = std::move(config);
    r.overrides = std::move(ov);
    r.x = x;
    runs.push_back(std::move(r));
  };
  for (const auto& [name, spec] : presets)
    add("preset", "preset-" + name, name, o.trace, spec, {"subcube_edge=" + std::to_string(trace_n)});
  // one mechanism off at a time, from the full design (paper.pbtxt: prefetch, non-blocking, post-caches, 2 pipelines)
  add("variant", "full", "full design (paper)", o.trace, paper, {});
  add("variant", "no-prefetch", "no prefetch (demand fetch)", o.trace, paper, {"prefetch.mode=NONE"});
  add("variant", "blocking", "blocking cache", o.trace, paper, {"cache.blocking=true"});
  add("variant", "no-postcache", "no post-caches", o.trace, paper, {"post_cache.entries=0"});
  add("variant", "1-pipeline", "1 pipeline", o.trace, paper, {"pipelines=1"});
  add("variant", "1-pipeline-no-postcache", "1 pipeline, no post-caches", o.trace, paper, {"pipelines=1", "post_cache.entries=0"});
  add("variant", "segments", "segments of " + std::to_string(o.segment_rows) + " rows", o.trace, paper,
      {"segment_rows=" + std::to_string(o.segment_rows)});
  if (o.sweeps) {
    for (uint32_t b : o.bank_counts)
      add("banks", "banks-" + std::to_string(b), std::to_string(b) + " banks", o.trace, paper,
          {"cache.banks=" + std::to_string(b)}, b);
    for (double l : o.latencies_ns)
      add("latency", "latency-" + format_number(l), format_number(l) + " ns", o.trace, paper,
          {"rdram.request_latency_ns=" + format_number(l)}, l);
    for (uint32_t n : o.subcube_edges) {
      std::string t = n == trace_n ? o.trace : edge_trace_path(dir, n);
      if (n != trace_n) edge_traces.push_back({n, t});
      add("n", "n-" + std::to_string(n), "n=" + std::to_string(n), t, paper, {"subcube_edge=" + std::to_string(n)}, n);
    }
  }
  plan_reuse(runs, o.trace, trace, edge_traces, dir, o);
  run_all(runs, dir, o.jobs, o.quiet, o.fidelity);
  const Run* full = nullptr;
  for (const Run& r : runs)
    if (r.name == "full") full = &r;
  if (!full->ok) throw Error(o.trace, "full design", full->error);

  // ---- tables and plots
  std::vector<const Run*> presets_runs = group(runs, "preset"), variants = group(runs, "variant");
  TextTable tp = runs_table(presets_runs, full), tv = runs_table(variants, full), te = effects_table(variants, *full);
  write_file_atomically(dir + "/presets.csv", tp.to_csv());
  write_file_atomically(dir + "/variants.csv", tv.to_csv());
  write_file_atomically(dir + "/effects.csv", te.to_csv());
  write_file_atomically(dir + "/runs.json", runs_json(runs));
  std::vector<const Run*> breakdown = presets_runs;
  for (const Run* v : variants)
    if (v->name != "full") breakdown.push_back(v);
  plot_breakdown(dir, breakdown);
  if (o.sweeps) {
    plot_sweep(dir, "fps_vs_banks", group(runs, "banks"), "Frame rate against the number of cache banks (paper design)",
               "cache banks per unit", false);
    plot_sweep(dir, "fps_vs_latency", group(runs, "latency"), "Frame rate against RDRAM request latency (paper design)",
               "RDRAM request latency (ns)", true);
    plot_sweep(dir, "fps_vs_n", group(runs, "n"), "Frame rate against sub-cube edge n (paper design, bank = N^2·4n)",
               "sub-cube edge n (object voxels)", true);
  }

  const pb::TraceHeader& h = trace.header();
  const pb::FrameStats& ft = full->report.totals();
  std::string md = "# Design-space report\n\n";
  md += "Scene: trace `" + fs::path(o.trace).filename().string() + "`, volume `" + h.volume().spec() + "` (" +
        std::to_string(h.volume().dim_x()) + "x" + std::to_string(h.volume().dim_y()) + "x" +
        std::to_string(h.volume().dim_z()) + "), " + std::to_string(trace.frame_count()) + " frames, image " +
        std::to_string(h.renderer().image_width()) + "x" + std::to_string(h.renderer().image_height()) + ", " +
        format_number(double(ft.samples())) + " samples, sub-cube edge n=" + std::to_string(trace_n) +
        " (object voxels; bank sizes over all 8 units, DESIGN §2.2). Replay fidelity: `" + o.fidelity + "`.\n\n";
  md += "All figures are measured by replaying the trace (MODEL.md); none is typed in. Times are per frame at the "
        "configuration's pipeline clock; *compute* is the time the critical pipeline spends taking samples, the "
        "stall columns add up with it to the frame time.\n\n";
  md += "## Full design\n\nThe paper's memory (`configs/memory/paper.pbtxt`): " + format_number(ft.fps(), 4) +
        " frames/s, " + format_number(ms_per_frame(full->report, double(ft.cycles())), 4) + " ms per frame, dominant stall " +
        dominant_stall(full->report) + ", " + format_number(double(ft.hazards())) + " hazards, SRAM " +
        kib_bits(full->report.sram().total_bits()) + " KiB.\n\n";
  md += "## Effect of each mechanism (one switched off at a time, ratio to the full design)\n\n" + te.to_markdown() +
        "\nThe stall column names the cause that the missing mechanism exposes; the traffic columns show where the "
        "extra time comes from (reloads with segments, main-cache reads without post-caches).\n\n";
  md += "## Variants in detail\n\n" + tv.to_markdown() + "\n";
  md += "## Presets (configs/memory/)\n\n" + tp.to_markdown() + "\n";
  md += "![frame-time breakdown](breakdown.png)\n\n";
  if (o.sweeps) {
    auto sweep_md = [&](const std::string& g, const std::string& title, const std::string& stem) {
      TextTable t = runs_table(group(runs, g), full);
      md += "## " + title + "\n\n" + t.to_markdown() + "\n![" + title + "](" + stem + ".png)\n\n";
    };
    sweep_md("banks", "Frame rate against bank count", "fps_vs_banks");
    sweep_md("latency", "Frame rate against RDRAM latency", "fps_vs_latency");
    sweep_md("n", "Frame rate against sub-cube edge n", "fps_vs_n");
    md += "The n sweep replays traces re-recorded from this trace's header (same volume, camera path, transfer "
          "function and image size) with the other sub-cube edges (`traces/`).\n\n";
  }
  md += "Files: `presets.csv`, `variants.csv`, `effects.csv`, `breakdown.csv` and the sweep CSVs beside the plots; "
        "`runs.json` lists every run and its report under `reports/`.\n";
  write_file_atomically(dir + "/report.md", md);
  size_t failed = 0;
  for (const Run& r : runs) failed += !r.ok;
  std::printf("report: %zu runs (%zu failed), full design %s fps; wrote %s/report.md\n", runs.size(), failed,
              format_number(ft.fps(), 4).c_str(), o.out.c_str());
  return 0;
}

}  // namespace volmem::analysis
