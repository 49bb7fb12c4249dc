#include "compare.h"

#include <cmath>
#include <cstdlib>

#include "format_util.h"
#include "json_io.h"
#include "output_file.h"
#include "stall_causes.h"
#include "status.h"

namespace volmem::analysis {
namespace {

constexpr double kOff = std::numeric_limits<double>::infinity();

void add(std::vector<MetricValue>& out, std::string name, std::string unit, double v, Worse w,
         ChangeBase b = ChangeBase::kOwnValue) {
  out.push_back(MetricValue{std::move(name), std::move(unit), v, w, b});
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

}  // namespace

std::vector<MetricValue> report_metrics(const pb::ReplayReport& r) {
  std::vector<MetricValue> m;
  const pb::FrameStats& t = r.totals();
  auto d = [](uint64_t v) { return static_cast<double>(v); };
  add(m, "samples", "samples", d(t.samples()), Worse::kNeither);
  add(m, "cycles", "cycles", d(t.cycles()), Worse::kHigher);
  add(m, "ideal_cycles", "cycles", d(t.ideal_cycles()), Worse::kNeither);
  add(m, "fps", "frames/s", t.fps(), Worse::kLower);
  const pb::StallCycles& s = t.stall_cycles();
  for (const replay::StallCause& c : replay::kStallCauses)
    add(m, std::string("stall.") + c.name, "cycles", d(c.of(s)), Worse::kHigher, ChangeBase::kBaseCycles);
  add(m, "hazards", "reads", d(t.hazards()), Worse::kHigher);
  add(m, "main_cache_reads", "reads", d(t.main_cache_reads()), Worse::kHigher);
  add(m, "max_unit_reads", "reads", d(t.max_unit_reads()), Worse::kHigher);
  add(m, "post_cache_hits", "reads", d(t.post_cache_hits()), Worse::kLower);
  add(m, "rdram_bytes", "bytes", d(t.rdram_bytes()), Worse::kHigher);
  add(m, "subcube_fills", "fills", d(t.subcube_fills()), Worse::kHigher);
  add(m, "bank_rotations", "rotations", d(t.bank_rotations()), Worse::kNeither);
  add(m, "subcubes_touched", "sub-cubes", d(t.subcubes_touched()), Worse::kNeither);
  if (r.has_image()) {
    const pb::ImageReport& im = r.image();
    add(m, "image.differing_pixels", "pixels", d(im.differing_pixels()), Worse::kHigher);
    add(m, "image.max_abs_error", "levels", im.max_abs_error(), Worse::kHigher);
    add(m, "image.psnr_db", "dB", im.psnr_db(), Worse::kLower);
  }
  add(m, "sram.cache_bits", "bits", d(r.sram().cache_bits()), Worse::kHigher);
  add(m, "sram.mapper_bits", "bits", d(r.sram().mapper_bits()), Worse::kHigher);
  add(m, "sram.total_bits", "bits", d(r.sram().total_bits()), Worse::kHigher);
  return m;
}

double default_tolerance_pct(const std::string& metric) {
  if (metric == "hazards" || starts_with(metric, "image.") || starts_with(metric, "sram.")) return 0;
  return 1.0;  // timing (cycles, fps, stall causes) and traffic
}

std::string tolerance_help() {
  return "Default tolerances: 1% for cycles, fps, every stall cause (measured in percent of the base "
         "report's total cycles), reads, post-cache hits, RDRAM bytes and fills; 0 for hazards, "
         "image.differing_pixels, image.max_abs_error, image.psnr_db and sram.* bits. Override with "
         "--tolerance METRIC=PCT (METRIC may end in '*', e.g. stall.*=5; PCT=off never fails).";
}

ToleranceTable ToleranceTable::parse(const std::vector<std::string>& args) {
  ToleranceTable t;
  for (const std::string& a : args) {
    const std::string where = "--tolerance " + a;
    auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == a.size())
      throw Error("", where, "expected METRIC=PCT, e.g. cycles=2 or stall.*=5 or hazards=off");
    std::string name = a.substr(0, eq), value = a.substr(eq + 1);
    if (!value.empty() && value.back() == '%') value.pop_back();
    double pct;
    if (value == "off") {
      pct = kOff;
    } else {
      char* end = nullptr;
      pct = std::strtod(value.c_str(), &end);
      if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(pct) || pct < 0)
        throw Error("", where, "tolerance '" + value + "' is not a non-negative percentage (or 'off')");
    }
    // reject names that match no metric: a typo must not silently disable nothing
    pb::ReplayReport probe;
    probe.mutable_image();
    bool known = false;
    for (const MetricValue& m : report_metrics(probe)) {
      bool glob = name.back() == '*';
      if (glob ? starts_with(m.name, name.substr(0, name.size() - 1)) : m.name == name) known = true;
    }
    if (!known) {
      std::string names;
      for (const MetricValue& m : report_metrics(probe)) names += (names.empty() ? "" : ", ") + m.name;
      throw Error("", where, "no metric named '" + name + "' (metrics: " + names + ")");
    }
    t.overrides_.emplace_back(name, pct);
  }
  return t;
}

double ToleranceTable::for_metric(const std::string& metric) const {
  double pct = default_tolerance_pct(metric);
  for (const auto& [name, value] : overrides_) {
    bool glob = name.back() == '*';
    if (glob ? starts_with(metric, name.substr(0, name.size() - 1)) : metric == name) pct = value;
  }
  return pct;
}

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kSame: return "same";
    case Verdict::kWithin: return "within";
    case Verdict::kImproved: return "improved";
    case Verdict::kRegressed: return "REGRESSED";
    case Verdict::kMissing: return "MISSING";
    case Verdict::kInfo: return "info";
  }
  return "?";
}

namespace {

MetricComparison compare_metric(const MetricValue& b, const MetricValue& n, double base_cycles,
                                double tolerance) {
  MetricComparison c;
  c.base = b;
  c.next = n;
  c.in_base = c.in_next = true;
  c.tolerance_pct = tolerance;
  c.change = n.value - b.value;
  double denom = b.base == ChangeBase::kBaseCycles ? base_cycles : std::fabs(b.value);
  if (c.change == 0) {
    c.change_pct = 0;
  } else if (denom == 0) {
    c.change_pct = c.change > 0 ? kOff : -kOff;
  } else {
    c.change_pct = 100.0 * c.change / denom;
  }
  // worsening as a non-negative percentage (0 when the metric improved or stayed)
  double worsening = b.worse == Worse::kHigher ? c.change_pct : b.worse == Worse::kLower ? -c.change_pct : 0;
  if (b.worse == Worse::kNeither) {
    c.verdict = c.change == 0 ? Verdict::kSame : Verdict::kInfo;
  } else if (c.change == 0) {
    c.verdict = Verdict::kSame;
  } else if (worsening < 0) {
    c.verdict = Verdict::kImproved;
  } else {
    c.verdict = worsening > tolerance ? Verdict::kRegressed : Verdict::kWithin;
  }
  return c;
}

}  // namespace

Comparison compare_reports(const pb::ReplayReport& base, const pb::ReplayReport& next,
                           const ToleranceTable& tolerances) {
  Comparison out;
  std::vector<MetricValue> bm = report_metrics(base), nm = report_metrics(next);
  double base_cycles = static_cast<double>(base.totals().cycles());
  for (const MetricValue& b : bm) {
    const MetricValue* n = nullptr;
    for (const MetricValue& x : nm)
      if (x.name == b.name) n = &x;
    if (!n) {
      MetricComparison c;
      c.base = b;
      c.in_base = true;
      c.tolerance_pct = tolerances.for_metric(b.name);
      // a check the base passed cannot be skipped silently (e.g. NEW ran without image data)
      c.verdict = std::isinf(c.tolerance_pct) ? Verdict::kInfo : Verdict::kMissing;
      out.rows.push_back(c);
      continue;
    }
    out.rows.push_back(compare_metric(b, *n, base_cycles, tolerances.for_metric(b.name)));
  }
  for (const MetricValue& n : nm) {
    bool in_base = false;
    for (const MetricValue& b : bm) in_base |= b.name == n.name;
    if (!in_base) {
      MetricComparison c;
      c.next = n;
      c.in_next = true;
      c.verdict = Verdict::kInfo;
      out.rows.push_back(c);
    }
  }
  if (base.trace() != next.trace())
    out.notes.push_back("the reports come from different traces: " + base.trace() + " vs " + next.trace());
  if (base.fidelity() != next.fidelity())
    out.notes.push_back("the reports use different fidelity levels: " + base.fidelity() + " vs " + next.fidelity());
  if (base.totals().samples() != next.totals().samples())
    out.notes.push_back("the sample counts differ, so the reports do not replay the same work");
  return out;
}

std::vector<std::string> Comparison::regressions() const {
  std::vector<std::string> r;
  for (const MetricComparison& c : rows) {
    if (c.verdict == Verdict::kRegressed) {
      r.push_back(c.base.name + " (" + format_percent(c.change_pct) + " > " + format_number(c.tolerance_pct) +
                  "% allowed)");
    } else if (c.verdict == Verdict::kMissing) {
      r.push_back(c.base.name + " (missing from the new report)");
    }
  }
  return r;
}

pb::ReplayReport load_report(const std::string& path) {
  pb::ReplayReport r;
  try {
    read_json_file(path, &r);
  } catch (const Error& e) {
    // the JSON parser's message spans lines (with a caret); CI logs want one line
    std::string problem;
    for (char c : e.problem()) {
      if (c == '\n' || c == '\r' || c == '^') c = ' ';
      if (c == ' ' && (problem.empty() || problem.back() == ' ')) continue;
      problem += c;
    }
    while (!problem.empty() && problem.back() == ' ') problem.pop_back();
    throw Error(e.file(), e.place(), problem, e.kind());
  }
  if (!r.has_totals()) throw Error(path, "totals", "not a replay report: it has no \"totals\" object");
  if (r.totals().samples() == 0 || r.totals().cycles() == 0)
    throw Error(path, "totals", "not a usable replay report: totals.samples and totals.cycles must be > 0");
  return r;
}

namespace {

TextTable comparison_table(const Comparison& c) {
  TextTable t;
  t.header = {"metric", "unit", "base", "new", "change", "change %", "tolerance", "verdict"};
  for (const MetricComparison& m : c.rows) {
    const MetricValue& any = m.in_base ? m.base : m.next;
    std::string tol = any.worse == Worse::kNeither ? "-"
                      : std::isinf(m.tolerance_pct) ? "off"
                                                    : format_number(m.tolerance_pct) + "%";
    std::string pct = format_percent(m.change_pct);
    if (any.base == ChangeBase::kBaseCycles && m.change != 0) pct += " of cycles";
    t.rows.push_back({any.name, any.unit, m.in_base ? format_number(m.base.value) : "-",
                      m.in_next ? format_number(m.next.value) : "-",
                      m.in_base && m.in_next ? format_number(m.change) : "-",
                      m.in_base && m.in_next ? pct : "-", tol, verdict_name(m.verdict)});
  }
  return t;
}

std::string summary_line(const Comparison& c) {
  std::vector<std::string> r = c.regressions();
  if (r.empty()) return "compare: all metrics within tolerance\n";
  std::string s = "compare: " + std::to_string(r.size()) + " regression" + (r.size() > 1 ? "s" : "") + ": ";
  for (size_t i = 0; i < r.size(); ++i) s += (i ? "; " : "") + r[i];
  return s + "\n";
}

}  // namespace

std::string format_comparison_text(const Comparison& c, const std::string& base_name,
                                   const std::string& next_name) {
  std::string s = "base: " + base_name + "\nnew:  " + next_name + "\n\n" + comparison_table(c).to_text();
  for (const std::string& n : c.notes) s += "note: " + n + "\n";
  return s + summary_line(c);
}

std::string format_comparison_markdown(const Comparison& c, const std::string& base_name,
                                       const std::string& next_name) {
  std::string s = "# Replay comparison\n\nbase: `" + base_name + "`  \nnew: `" + next_name + "`\n\n" +
                  comparison_table(c).to_markdown() + "\n";
  for (const std::string& n : c.notes) s += "Note: " + n + "\n\n";
  return s + "**" + summary_line(c).substr(0, summary_line(c).size() - 1) + "**\n";
}

}  // namespace volmem::analysis
