#include "compare.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "format_util.h"
#include "json_io.h"
#include "json_writer.h"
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

double ms_per_frame(const pb::ReplayReport& r, double cycles) {
  return cycles / (r.config().clock_mhz() * 1e3) / std::max(1, r.frames_size());
}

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
    add(m, "image.max_abs_error", "of full scale", im.max_abs_error(), Worse::kHigher);
    // absent psnr_db: infinite (no channel differs; load_report turns the old 999 into that)
    add(m, "image.psnr_db", "dB", im.has_psnr_db() ? im.psnr_db() : kOff, Worse::kLower);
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
  c.change = n.value == b.value ? 0 : n.value - b.value;  // inf == inf (identical images): no change
  double denom = b.base == ChangeBase::kBaseCycles ? base_cycles : std::fabs(b.value);
  if (c.change == 0) {
    c.change_pct = 0;
  } else if (denom == 0 || std::isinf(c.change) || std::isinf(denom)) {  // to or from an infinite PSNR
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
    if (c.verdict == Verdict::kRegressed && std::isinf(c.base.value - c.next.value)) {
      // e.g. image.psnr_db from inf (identical) to 38.2: a percentage says nothing
      r.push_back(c.base.name + " (" + format_number(c.base.value) + " -> " + format_number(c.next.value) + " " +
                  c.base.unit + ")");
    } else if (c.verdict == Verdict::kRegressed) {
      r.push_back(c.base.name + " (" + format_percent(c.change_pct) + " > " + format_number(c.tolerance_pct) +
                  "% allowed)");
    } else if (c.verdict == Verdict::kMissing) {
      r.push_back(c.base.name + " (missing from the new report)");
    }
  }
  return r;
}

namespace {

// Reports written before 2026-12-18 stored an infinite PSNR as 999 and had no `identical` flag.
template <class ImageFields>
void normalize_legacy_psnr(ImageFields* im) {
  if (im->has_psnr_db() && im->psnr_db() >= 999) im->clear_psnr_db();
  if (im->differing_pixels() == 0) im->set_identical(true);
}

void normalize_legacy_image(pb::ImageReport* im) {
  normalize_legacy_psnr(im);
  for (pb::FrameImage& f : *im->mutable_frames()) normalize_legacy_psnr(f.mutable_comparison());
}

}  // namespace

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
  if (r.has_image()) normalize_legacy_image(r.mutable_image());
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

namespace {

const char* worse_name(Worse w) {
  return w == Worse::kHigher ? "higher" : w == Worse::kLower ? "lower" : "neither";
}

// A JSON value for a number that may be infinite (JSON has no infinity).
void json_value(JsonWriter& j, double v) {
  if (std::isinf(v)) j.string(v > 0 ? "inf" : "-inf");
  else j.number(v, 9);
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        // XML 1.0 forbids most control characters; a file name could carry one
        if (static_cast<unsigned char>(ch) < 0x20 && ch != '\t' && ch != '\n') out += '?';
        else out += ch;
    }
  }
  return out;
}

}  // namespace

std::string format_comparison_json(const Comparison& c, const std::string& base_name,
                                   const std::string& next_name) {
  JsonWriter j;
  const std::vector<std::string> regressions = c.regressions();
  j.begin_object();
  j.line(2).key("base").string(base_name);
  j.line(2).key("new").string(next_name);
  j.line(2).key("passed").boolean(regressions.empty());
  j.line(2).key("regressions").begin_array();
  for (const std::string& r : regressions) j.string(r);
  j.end_array();
  j.line(2).key("notes").begin_array();
  for (const std::string& n : c.notes) j.string(n);
  j.end_array();
  j.line(2).key("metrics").begin_array();
  for (const MetricComparison& m : c.rows) {
    const MetricValue& any = m.in_base ? m.base : m.next;
    j.line(4).begin_object().key("name").string(any.name).key("unit").string(any.unit);
    j.key("worse").string(worse_name(any.worse));
    j.key("base");
    if (m.in_base) json_value(j, m.base.value); else j.number_text("null");
    j.key("new");
    if (m.in_next) json_value(j, m.next.value); else j.number_text("null");
    j.key("change");
    if (m.in_base && m.in_next) json_value(j, m.change); else j.number_text("null");
    j.key("change_pct");
    if (m.in_base && m.in_next) json_value(j, m.change_pct); else j.number_text("null");
    j.key("change_of").string(any.base == ChangeBase::kBaseCycles ? "base cycles" : "base value");
    j.key("tolerance_pct");
    if (any.worse == Worse::kNeither || std::isinf(m.tolerance_pct)) j.number_text("null");
    else j.number(m.tolerance_pct, 9);
    j.key("verdict").string(verdict_name(m.verdict)).end_object();
  }
  j.line(2).end_array();
  j.line(0).end_object();
  return j.text() + "\n";
}

std::string format_comparison_junit(const Comparison& c, const std::string& base_name,
                                    const std::string& next_name) {
  size_t failures = 0, skipped = 0;
  for (const MetricComparison& m : c.rows) {
    failures += m.verdict == Verdict::kRegressed || m.verdict == Verdict::kMissing;
    skipped += m.verdict == Verdict::kInfo;
  }
  const std::string suite = "volmem compare " + base_name + " vs " + next_name;
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += "<testsuites name=\"" + xml_escape(suite) + "\" tests=\"" + std::to_string(c.rows.size()) +
       "\" failures=\"" + std::to_string(failures) + "\">\n";
  x += "  <testsuite name=\"" + xml_escape(suite) + "\" tests=\"" + std::to_string(c.rows.size()) +
       "\" failures=\"" + std::to_string(failures) + "\" errors=\"0\" skipped=\"" + std::to_string(skipped) +
       "\">\n";
  const std::vector<std::string> regressions = c.regressions();
  for (const MetricComparison& m : c.rows) {
    const MetricValue& any = m.in_base ? m.base : m.next;
    const std::string values = "base " + (m.in_base ? format_number(m.base.value) : std::string("-")) + ", new " +
                               (m.in_next ? format_number(m.next.value) : std::string("-")) + " " + any.unit;
    x += "    <testcase classname=\"volmem.compare\" name=\"" + xml_escape(any.name) + "\">";
    if (m.verdict == Verdict::kRegressed || m.verdict == Verdict::kMissing) {
      std::string why = values;
      for (const std::string& r : regressions)
        if (r.compare(0, any.name.size() + 2, any.name + " (") == 0) why = r + ": " + values;
      x += "\n      <failure message=\"" + xml_escape(why) + "\" type=\"" + verdict_name(m.verdict) + "\"/>\n    ";
    } else if (m.verdict == Verdict::kInfo) {
      x += "\n      <skipped message=\"" + xml_escape("for information: " + values) + "\"/>\n    ";
    } else {
      x += "<system-out>" + xml_escape(std::string(verdict_name(m.verdict)) + ": " + values) + "</system-out>";
    }
    x += "</testcase>\n";
  }
  for (const std::string& n : c.notes) x += "    <system-err>" + xml_escape("note: " + n) + "</system-err>\n";
  return x + "  </testsuite>\n</testsuites>\n";
}

}  // namespace volmem::analysis
