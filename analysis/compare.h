// `analysis compare BASE.json NEW.json`: every metric of two replay reports side by side, with a
// direction-aware verdict against per-metric tolerances (DESIGN §1: CI fails a change that makes a
// memory design slower or wrong). Exit 0 all within tolerance, 1 any regression, 2 bad input.
#pragma once
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "report.pb.h"

namespace volmem::analysis {

// Which way a metric gets worse.
enum class Worse { kHigher, kLower, kNeither };

// How a metric's change is measured against its tolerance.
enum class ChangeBase {
  kOwnValue,    // percent of the base value (a base of 0: any worsening is an infinite change)
  kBaseCycles,  // percent of the base report's total cycles (stall causes: a 0-cycle base is common)
};

struct MetricValue {
  std::string name;   // "cycles", "stall.bank_wait", "image.differing_pixels", ...
  std::string unit;   // "cycles", "frames/s", "bytes", ...
  double value = 0;
  Worse worse = Worse::kNeither;
  ChangeBase base = ChangeBase::kOwnValue;
};

// The metrics of a report in table order; image.* only when the report has an image comparison.
std::vector<MetricValue> report_metrics(const pb::ReplayReport& report);

// Milliseconds per frame of `cycles` counted over the whole report (e.g. its total cycles, or one stall
// cause), at the config's pipeline clock; the frame count is at least 1.
double ms_per_frame(const pb::ReplayReport& report, double cycles);

// Default tolerance in percent for a metric name (documented in --help and docs/ci-example.md):
// 1% for timing and traffic, 0 for hazards, image metrics and SRAM bits.
double default_tolerance_pct(const std::string& metric);

// "--tolerance METRIC=PCT" overrides. METRIC is a metric name, or a prefix ending in '*'
// ("stall.*"); PCT is a non-negative number or "off" (never fails). Later arguments win.
class ToleranceTable {
 public:
  static ToleranceTable parse(const std::vector<std::string>& args);  // throws volmem::Error
  double for_metric(const std::string& metric) const;                  // percent; +inf = off
 private:
  std::vector<std::pair<std::string, double>> overrides_;
};

enum class Verdict { kSame, kWithin, kImproved, kRegressed, kMissing, kInfo };
const char* verdict_name(Verdict v);

struct MetricComparison {
  MetricValue base, next;
  bool in_base = false, in_next = false;
  double change = 0;       // next - base
  double change_pct = 0;   // signed, in the metric's ChangeBase; +-inf when the base is 0
  double tolerance_pct = 0;
  Verdict verdict = Verdict::kSame;
};

struct Comparison {
  std::vector<MetricComparison> rows;
  std::vector<std::string> notes;  // e.g. different traces or fidelity levels
  std::vector<std::string> regressions() const;  // "cycles (+5.20% > 1%)"
};

Comparison compare_reports(const pb::ReplayReport& base, const pb::ReplayReport& next,
                           const ToleranceTable& tolerances);

// Reads a report, rejecting files that are not replay reports (missing totals or samples).
pb::ReplayReport load_report(const std::string& path);

std::string format_comparison_text(const Comparison& c, const std::string& base_name,
                                   const std::string& next_name);
std::string format_comparison_markdown(const Comparison& c, const std::string& base_name,
                                       const std::string& next_name);

// The comparison as JSON (docs/ci-example.md): every metric with base, new, change, change_pct,
// tolerance_pct and verdict; a value a report lacks is null, an infinite one (a PSNR of identical
// images, a change from a base of 0) the string "inf" or "-inf"; tolerance_pct null when off.
std::string format_comparison_json(const Comparison& c, const std::string& base_name,
                                   const std::string& next_name);
// The comparison as JUnit XML, one test case per metric (a regression or missing metric is a
// failure, an informational metric is skipped), for CI systems that display test results.
std::string format_comparison_junit(const Comparison& c, const std::string& base_name,
                                    const std::string& next_name);

// The defaults as text, for --help.
std::string tolerance_help();

}  // namespace volmem::analysis
