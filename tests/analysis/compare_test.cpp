// analysis compare: tolerance parsing, direction-aware verdicts, and every exit status of the CLI
// (0 same, 1 regression, 2 bad input: truncated JSON, missing file, wrong schema, bad flag).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>

#include "compare.h"
#include "json_io.h"
#include "status.h"
#include "test_util.h"

namespace volmem::analysis {
namespace {

using testing::sample_report;
using testing::TempDir;
using testing::write_text;

int run_compare(const std::string& args) {
  std::string cmd = std::string(ANALYSIS_BIN) + " compare " + args + " >/dev/null 2>&1";
  int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

const MetricComparison& row(const Comparison& c, const std::string& name) {
  for (const MetricComparison& m : c.rows)
    if ((m.in_base ? m.base.name : m.next.name) == name) return m;
  throw std::runtime_error("no row " + name);
}

TEST(ToleranceTest, DefaultsAreOnePercentForTimingAndZeroForCorrectness) {
  EXPECT_EQ(default_tolerance_pct("cycles"), 1.0);
  EXPECT_EQ(default_tolerance_pct("fps"), 1.0);
  EXPECT_EQ(default_tolerance_pct("stall.bank_wait"), 1.0);
  EXPECT_EQ(default_tolerance_pct("hazards"), 0.0);
  EXPECT_EQ(default_tolerance_pct("image.differing_pixels"), 0.0);
  EXPECT_EQ(default_tolerance_pct("sram.total_bits"), 0.0);
}

TEST(ToleranceTest, ParsesNamesGlobsOffAndLaterWins) {
  ToleranceTable t = ToleranceTable::parse({"cycles=2.5", "stall.*=5", "stall.bandwidth=7%", "hazards=off"});
  EXPECT_EQ(t.for_metric("cycles"), 2.5);
  EXPECT_EQ(t.for_metric("stall.bank_wait"), 5);
  EXPECT_EQ(t.for_metric("stall.bandwidth"), 7);
  EXPECT_TRUE(std::isinf(t.for_metric("hazards")));
  EXPECT_EQ(t.for_metric("fps"), 1.0);  // untouched default
}

TEST(ToleranceTest, RejectsMalformedArguments) {
  for (const char* bad : {"cycles", "cycles=", "=3", "cycles=-1", "cycles=abc", "cycles=1x", "nosuch=1", "nosuch*=1"}) {
    EXPECT_THROW(ToleranceTable::parse({bad}), Error) << bad;
  }
}

TEST(CompareTest, IdenticalReportsHaveNoRegression) {
  pb::ReplayReport r = sample_report();
  Comparison c = compare_reports(r, r, ToleranceTable{});
  EXPECT_TRUE(c.regressions().empty());
  for (const MetricComparison& m : c.rows) EXPECT_EQ(m.verdict, Verdict::kSame) << m.base.name;
}

TEST(CompareTest, DirectionAware) {
  pb::ReplayReport base = sample_report(), faster = base, slower = base;
  // faster: fewer cycles, higher fps -> improvements, never a regression
  faster.mutable_totals()->set_cycles(1000000);
  faster.mutable_totals()->set_fps(base.totals().fps() * 1.1);
  Comparison c = compare_reports(base, faster, ToleranceTable{});
  EXPECT_TRUE(c.regressions().empty());
  EXPECT_EQ(row(c, "cycles").verdict, Verdict::kImproved);
  EXPECT_EQ(row(c, "fps").verdict, Verdict::kImproved);
  // slower by 2%: both cycles (higher = worse) and fps (lower = worse) regress at the 1% default
  slower.mutable_totals()->set_cycles(1122000);
  slower.mutable_totals()->set_fps(base.totals().fps() / 1.02);
  c = compare_reports(base, slower, ToleranceTable{});
  EXPECT_EQ(row(c, "cycles").verdict, Verdict::kRegressed);
  EXPECT_NEAR(row(c, "cycles").change_pct, 2.0, 1e-9);
  EXPECT_EQ(row(c, "fps").verdict, Verdict::kRegressed);
  ASSERT_EQ(c.regressions().size(), 2u);
  EXPECT_NE(c.regressions()[0].find("cycles"), std::string::npos);
  // the same change within a 3% tolerance passes
  c = compare_reports(base, slower, ToleranceTable::parse({"cycles=3", "fps=3"}));
  EXPECT_TRUE(c.regressions().empty());
  EXPECT_EQ(row(c, "cycles").verdict, Verdict::kWithin);
}

TEST(CompareTest, StallChangesAreMeasuredAgainstBaseCycles) {
  pb::ReplayReport base = sample_report(), next = base;
  // demand_miss goes from 0 to 5500 cycles: 0.5% of the base's 1.1e6 cycles, within 1%
  next.mutable_totals()->mutable_stall_cycles()->set_demand_miss(5500);
  Comparison c = compare_reports(base, next, ToleranceTable{});
  EXPECT_NEAR(row(c, "stall.demand_miss").change_pct, 0.5, 1e-9);
  EXPECT_EQ(row(c, "stall.demand_miss").verdict, Verdict::kWithin);
  // 22000 cycles = 2% of the base cycles: regression
  next.mutable_totals()->mutable_stall_cycles()->set_demand_miss(22000);
  c = compare_reports(base, next, ToleranceTable{});
  EXPECT_EQ(row(c, "stall.demand_miss").verdict, Verdict::kRegressed);
}

TEST(CompareTest, AnyHazardOrDifferingPixelIsARegression) {
  pb::ReplayReport base = sample_report(), next = base;
  next.mutable_totals()->set_hazards(1);
  next.mutable_image()->set_differing_pixels(3);
  next.mutable_image()->set_psnr_db(48.0);
  Comparison c = compare_reports(base, next, ToleranceTable{});
  EXPECT_EQ(row(c, "hazards").verdict, Verdict::kRegressed);
  EXPECT_EQ(row(c, "image.differing_pixels").verdict, Verdict::kRegressed);
  EXPECT_EQ(row(c, "image.psnr_db").verdict, Verdict::kRegressed);  // lower PSNR = worse
  EXPECT_EQ(c.regressions().size(), 3u);
  c = compare_reports(base, next, ToleranceTable::parse({"hazards=off", "image.*=off"}));
  EXPECT_TRUE(c.regressions().empty());
}

TEST(CompareTest, ImageMissingFromNewReportFails) {
  pb::ReplayReport base = sample_report(), next = base;
  next.clear_image();  // e.g. NEW replayed at timing fidelity: the image can no longer be checked
  Comparison c = compare_reports(base, next, ToleranceTable{});
  EXPECT_EQ(row(c, "image.differing_pixels").verdict, Verdict::kMissing);
  EXPECT_FALSE(c.regressions().empty());
}

TEST(CompareTest, LoadReportRejectsNonReports) {
  TempDir d;
  write_text(d.file("trunc.json"), "{\"totals\": ");
  write_text(d.file("schema.json"), "{\"frobnicate\": 1}");
  write_text(d.file("empty.json"), "{}");
  EXPECT_THROW(load_report(d.file("trunc.json")), Error);
  EXPECT_THROW(load_report(d.file("schema.json")), Error);
  EXPECT_THROW(load_report(d.file("empty.json")), Error);
  EXPECT_THROW(load_report(d.file("absent.json")), Error);
  write_json_file(d.file("good.json"), sample_report());
  EXPECT_EQ(load_report(d.file("good.json")).totals().cycles(), 1100000u);
}

TEST(CompareCliTest, ExitStatuses) {
  TempDir d;
  pb::ReplayReport base = sample_report(), slow = base;
  slow.mutable_totals()->set_cycles(1300000);
  slow.mutable_totals()->set_fps(base.totals().fps() * 11 / 13);
  write_json_file(d.file("base.json"), base);
  write_json_file(d.file("slow.json"), slow);
  write_text(d.file("trunc.json"), "{\"totals\": ");
  write_text(d.file("schema.json"), "{\"totals\": {\"cycles\": \"5\"}, \"colour\": 3}");
  const std::string b = d.file("base.json"), s = d.file("slow.json");
  EXPECT_EQ(run_compare(b + " " + b), 0);
  EXPECT_EQ(run_compare(s + " " + b), 0);  // faster than the baseline: fine
  EXPECT_EQ(run_compare(b + " " + s), 1);
  EXPECT_EQ(run_compare(b + " " + s + " --tolerance cycles=20 --tolerance fps=20"), 0);
  EXPECT_EQ(run_compare(b + " " + d.file("trunc.json")), 2);
  EXPECT_EQ(run_compare(b + " " + d.file("schema.json")), 2);
  EXPECT_EQ(run_compare(b + " " + d.file("missing.json")), 2);
  EXPECT_EQ(run_compare(d.str() + " " + b), 2);  // a directory
  EXPECT_EQ(run_compare(b + " " + b + " --tolerance cycles=lots"), 2);
  EXPECT_EQ(run_compare(b), 2);  // NEW missing
  // --markdown writes the table
  EXPECT_EQ(run_compare(b + " " + s + " --markdown " + d.file("cmp.md")), 1);
  std::ifstream md(d.file("cmp.md"));
  std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| cycles |"), std::string::npos);
  EXPECT_NE(text.find("REGRESSED"), std::string::npos);
}

}  // namespace
}  // namespace volmem::analysis
