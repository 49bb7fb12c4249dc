#include "fidelity.h"

#include <google/protobuf/struct.pb.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <memory>

#include "format_util.h"
#include "json_io.h"
#include "output_file.h"
#include "stall_causes.h"
#include "status.h"

namespace volmem::analysis {
namespace {

using replay::kStallCauses;
using StallField = replay::StallCause;

// Relative error in percent; a zero reference with a zero value is exact, otherwise infinite.
double relative_error_pct(double value, double reference) {
  if (reference == 0) return value == 0 ? 0 : INFINITY;
  return (value - reference) / reference * 100.0;
}

// A stall cause's error is given relative to the reference's total cycles: causes are often zero in
// the reference, and what matters is how much of the frame time the level gets wrong.
double stall_error_pct(uint64_t value, uint64_t reference, uint64_t reference_cycles) {
  if (reference_cycles == 0) return 0;
  return (double(value) - double(reference)) / double(reference_cycles) * 100.0;
}

double speedup(const pb::ReplayReport& r, const pb::ReplayReport& ref) {
  double w = r.replay_speed().wall_seconds();
  return w > 0 ? ref.replay_speed().wall_seconds() / w : INFINITY;
}

double cpu_speedup(const FidelityLevelResult& r, const FidelityLevelResult& ref) {
  return r.cpu_seconds > 0 ? ref.cpu_seconds / r.cpu_seconds : INFINITY;
}

// The Pareto table's figures of one level (fidelity.h, ParetoRow).
std::vector<ParetoRow> pareto_rows_of(const std::vector<FidelityLevelResult>& results) {
  std::vector<ParetoRow> rows;
  if (results.empty()) return rows;
  const pb::FrameStats& rt = results.front().report.totals();
  const FidelityLevelResult* timing = nullptr;
  for (const FidelityLevelResult& r : results)
    if (r.level == replay::Fidelity::kTiming) timing = &r;
  for (const FidelityLevelResult& r : results) {
    ParetoRow row;
    row.level = r.level;
    const uint32_t frames = std::max<uint32_t>(1, r.report.frame_count());
    row.cpu_ms_per_frame = r.cpu_seconds * 1000.0 / frames;
    row.speedup_vs_timing = timing ? cpu_speedup(r, *timing) : NAN;
    const pb::FrameStats& t = r.report.totals();
    row.cycles_error_pct = relative_error_pct(double(t.cycles()), double(rt.cycles()));
    row.error_pct = std::fabs(row.cycles_error_pct);
    for (size_t i = 0; i < kStallCauses.size(); ++i) {
      row.stall_error_pct[i] = stall_error_pct(kStallCauses[i].of(t.stall_cycles()), kStallCauses[i].of(rt.stall_cycles()), rt.cycles());
      row.error_pct = std::max(row.error_pct, std::fabs(row.stall_error_pct[i]));
    }
    rows.push_back(row);
  }
  // dominated: another level is at least as fast and at least as accurate, and strictly one of them
  for (ParetoRow& a : rows)
    for (const ParetoRow& b : rows) {
      if (&a == &b) continue;
      const bool no_slower = b.cpu_ms_per_frame <= a.cpu_ms_per_frame, no_worse = b.error_pct <= a.error_pct;
      const bool better = b.cpu_ms_per_frame < a.cpu_ms_per_frame || b.error_pct < a.error_pct;
      if (no_slower && no_worse && better && a.dominated_by.empty()) a.dominated_by = replay::fidelity_name(b.level);
    }
  return rows;
}


}  // namespace

std::vector<FidelityLevelResult> run_fidelity_study(const TraceReader& trace, const pb::MemoryConfig& config,
                                                    uint32_t frame_first, uint32_t frame_end, unsigned threads,
                                                    const std::vector<replay::Fidelity>& levels) {
  std::vector<FidelityLevelResult> out;
  for (replay::Fidelity level : levels) {
    replay::ReplayOptions options;
    options.fidelity = level;
    options.frames = {frame_first, frame_end};
    options.threads = threads;
    const std::clock_t cpu0 = std::clock();
    pb::ReplayReport report = replay::run_replay(trace, config, options);
    out.push_back({level, std::move(report), double(std::clock() - cpu0) / CLOCKS_PER_SEC});
  }
  return out;
}

std::vector<ParetoRow> fidelity_pareto(const std::vector<FidelityLevelResult>& results) {
  return pareto_rows_of(results);
}

std::string fidelity_pareto_text(const std::vector<FidelityLevelResult>& results, bool markdown) {
  if (results.empty()) return "";
  TextTable t;
  t.header = {"level", "cpu ms/frame", "speed-up vs timing", "cycles err"};
  for (const StallField& f : kStallCauses) t.header.push_back(std::string(f.name) + " err");
  t.header.push_back("pareto");
  for (const ParetoRow& r : pareto_rows_of(results)) {
    std::vector<std::string> row = {replay::fidelity_name(r.level), format_number(r.cpu_ms_per_frame, 4),
                                    std::isnan(r.speedup_vs_timing) ? "-" : format_number(r.speedup_vs_timing, 4) + "x",
                                    format_percent(r.cycles_error_pct)};
    for (double e : r.stall_error_pct) row.push_back(format_percent(e));
    row.push_back(r.dominated_by.empty() ? "optimal" : "dominated by " + r.dominated_by);
    t.rows.push_back(row);
  }
  const std::string ref = replay::fidelity_name(results.front().level);
  std::string s = markdown ? "Pareto table: CPU time per frame, speed-up over `timing`, error against `" + ref +
                                 "` (cycles; each stall cause as a share of its cycles); a level is dominated when "
                                 "another is at least as fast and at least as accurate (largest of those errors).\n\n"
                           : "pareto (cpu time per frame; errors vs " + ref +
                                 ", stall causes as % of its cycles; dominated = another level is no slower and no less accurate)\n";
  return s + (markdown ? t.to_markdown() : t.to_text());
}

std::string fidelity_table_text(const std::vector<FidelityLevelResult>& results, bool markdown) {
  if (results.empty()) return "";
  const pb::ReplayReport& ref = results.front().report;
  const pb::FrameStats& rt = ref.totals();
  TextTable speed;
  speed.header = {"level", "wall s", "cpu s", "samples/s", "speed-up", "cpu speed-up", "cycles", "cycles err", "fps", "fps err"};
  TextTable stalls;
  stalls.header = {"level"};
  for (const StallField& f : kStallCauses) stalls.header.push_back(std::string(f.name) + " (err)");
  for (const FidelityLevelResult& r : results) {
    const pb::FrameStats& t = r.report.totals();
    speed.rows.push_back({replay::fidelity_name(r.level), format_number(r.report.replay_speed().wall_seconds(), 4),
                          format_number(r.cpu_seconds, 4), format_number(r.report.replay_speed().samples_per_second(), 4),
                          format_number(speedup(r.report, ref), 4) + "x",
                          format_number(cpu_speedup(r, results.front()), 4) + "x", format_number(double(t.cycles())),
                          format_percent(relative_error_pct(double(t.cycles()), double(rt.cycles()))),
                          format_number(t.fps(), 5), format_percent(relative_error_pct(t.fps(), rt.fps()))});
    std::vector<std::string> row = {replay::fidelity_name(r.level)};
    for (const StallField& f : kStallCauses) {
      uint64_t v = f.of(t.stall_cycles()), rv = f.of(rt.stall_cycles());
      row.push_back(format_number(double(v)) + " (" + format_percent(stall_error_pct(v, rv, rt.cycles())) + ")");
    }
    stalls.rows.push_back(row);
  }
  std::string s;
  s += markdown ? speed.to_markdown() : speed.to_text();
  s += "\n";
  s += markdown ? "Stall cycles by cause; in parentheses the error against `" + std::string(replay::fidelity_name(results.front().level)) +
                      "` as a percentage of its total cycles.\n\n"
                : "stall cycles by cause (error vs " + std::string(replay::fidelity_name(results.front().level)) +
                      ", % of its cycles)\n";
  s += markdown ? stalls.to_markdown() : stalls.to_text();
  s += "\n";
  s += fidelity_pareto_text(results, markdown);
  return s;
}

std::string fidelity_json(const std::vector<FidelityLevelResult>& results, const std::string& trace_path,
                          const std::string& config_name) {
  using google::protobuf::Struct;
  using google::protobuf::Value;
  Struct root;
  auto& fields = *root.mutable_fields();
  fields["trace"].set_string_value(trace_path);
  fields["config"].set_string_value(config_name);
  if (!results.empty()) fields["reference_level"].set_string_value(replay::fidelity_name(results.front().level));
  auto* levels = fields["levels"].mutable_list_value();
  auto num = [](Value* v, double x) {
    if (std::isfinite(x)) v->set_number_value(x); else v->set_string_value(x > 0 ? "inf" : "-inf");
  };
  const pb::ReplayReport* ref = results.empty() ? nullptr : &results.front().report;
  const std::vector<ParetoRow> pareto = pareto_rows_of(results);
  for (size_t li = 0; li < results.size(); ++li) {
    const FidelityLevelResult& r = results[li];
    const pb::FrameStats& t = r.report.totals();
    const pb::FrameStats& rt = ref->totals();
    Struct lv;
    auto& f = *lv.mutable_fields();
    f["fidelity"].set_string_value(replay::fidelity_name(r.level));
    num(&f["wall_seconds"], r.report.replay_speed().wall_seconds());
    num(&f["samples_per_second"], r.report.replay_speed().samples_per_second());
    num(&f["speedup_vs_reference"], speedup(r.report, *ref));
    num(&f["cpu_seconds"], r.cpu_seconds);
    num(&f["cpu_speedup_vs_reference"], cpu_speedup(r, results.front()));
    num(&f["samples"], double(t.samples()));
    num(&f["cycles"], double(t.cycles()));
    num(&f["fps"], t.fps());
    num(&f["cycles_error_pct"], relative_error_pct(double(t.cycles()), double(rt.cycles())));
    num(&f["fps_error_pct"], relative_error_pct(t.fps(), rt.fps()));
    num(&f["hazards"], double(t.hazards()));
    num(&f["main_cache_reads"], double(t.main_cache_reads()));
    num(&f["subcube_fills"], double(t.subcube_fills()));
    num(&f["cpu_ms_per_frame"], pareto[li].cpu_ms_per_frame);
    if (!std::isnan(pareto[li].speedup_vs_timing)) num(&f["cpu_speedup_vs_timing"], pareto[li].speedup_vs_timing);
    num(&f["max_error_pct"], pareto[li].error_pct);
    f["pareto"].set_string_value(pareto[li].dominated_by.empty() ? "optimal" : "dominated");
    if (!pareto[li].dominated_by.empty()) f["dominated_by"].set_string_value(pareto[li].dominated_by);
    Struct stall, stall_err;
    for (const StallField& sf : kStallCauses) {
      uint64_t v = sf.of(t.stall_cycles()), rv = sf.of(rt.stall_cycles());
      num(&(*stall.mutable_fields())[sf.name], double(v));
      num(&(*stall_err.mutable_fields())[sf.name], stall_error_pct(v, rv, rt.cycles()));
    }
    *f["stall_cycles"].mutable_struct_value() = stall;
    *f["stall_error_pct_of_cycles"].mutable_struct_value() = stall_err;
    auto* models = f["models"].mutable_list_value();
    for (const std::string& m : r.report.models()) models->add_values()->set_string_value(m);
    auto* dropped = f["dropped"].mutable_list_value();
    for (const std::string& d : r.report.dropped()) dropped->add_values()->set_string_value(d);
    *levels->add_values()->mutable_struct_value() = lv;
  }
  return to_json(root);
}

}  // namespace volmem::analysis
