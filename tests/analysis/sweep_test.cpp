// analysis sweep: cross product and names, resume of an interrupted sweep (finished points are not
// redone, stale temporary files and damaged reports are), --emit-jobs lines, collect.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>

#include "format_util.h"
#include "json_io.h"
#include "status.h"
#include "replay.h"
#include "sweep.h"
#include "sweep_plot.h"
#include "test_util.h"

namespace fs = std::filesystem;

namespace volmem::analysis {
namespace {

using testing::sample_report;
using testing::TempDir;
using testing::write_text;

SweepSpec spec_in(const TempDir& d) {
  write_text(d.file("mem.pbtxt"), "name: \"test\"\nsubcube_edge: 4\n");
  SweepSpec s;
  s.trace = d.file("scene.trace");  // never opened: the runner is injected
  s.config = d.file("mem.pbtxt");
  s.axes = {parse_vary("pipelines=1,2"), parse_vary("cache.banks=3,4")};
  return s;
}

// A report whose recorded inputs are those of point p of spec s (what replay::run_replay records).
pb::ReplayReport report_for(const SweepSpec& s, const SweepPoint& p) {
  pb::ReplayReport r = sample_report();
  r.set_trace(s.trace);
  r.set_fidelity(s.fidelity);
  r.set_tool_version(VOLMEM_VERSION);
  std::vector<std::string> overrides = s.fixed_overrides;
  for (const std::string& o : p.overrides()) overrides.push_back(o);
  *r.mutable_config() = replay::load_memory_config(s.config, overrides);
  return r;
}

// Counts the points it runs; its report carries the point's pipelines value in the cycles.
struct CountingRunner {
  std::mutex mu;
  std::multiset<std::string> ran;
  std::string fail_on;
  PointRunner runner() {
    return [this](const SweepSpec& s, const SweepPoint& p) {
      {
        std::lock_guard<std::mutex> lock(mu);
        ran.insert(p.name);
      }
      if (p.name == fail_on) throw Error("", p.name, "simulated crash");
      pb::ReplayReport r = report_for(s, p);
      r.mutable_totals()->set_cycles(1000 * std::stoi(p.assignments[0].second));
      return r;
    };
  }
};

TEST(SweepTest, ParseVary) {
  SweepAxis a = parse_vary("rdram.request_latency_ns=60,120,240");
  EXPECT_EQ(a.field, "rdram.request_latency_ns");
  EXPECT_EQ(a.values, (std::vector<std::string>{"60", "120", "240"}));
  for (const char* bad : {"pipelines", "pipelines=", "=1,2", "pipelines=1,,2"}) EXPECT_THROW(parse_vary(bad), Error) << bad;
}

TEST(SweepTest, CrossProductFirstAxisSlowest) {
  std::vector<SweepPoint> p = expand_sweep({parse_vary("pipelines=1,2"), parse_vary("cache.banks=3,4,5")});
  ASSERT_EQ(p.size(), 6u);
  EXPECT_EQ(p[0].name, "pipelines-1__cache.banks-3");
  EXPECT_EQ(p[1].name, "pipelines-1__cache.banks-4");
  EXPECT_EQ(p[5].name, "pipelines-2__cache.banks-5");
  EXPECT_EQ(p[4].overrides(), (std::vector<std::string>{"pipelines=2", "cache.banks=4"}));
  std::set<std::string> names;
  for (auto& q : p) names.insert(q.name);
  EXPECT_EQ(names.size(), 6u);
}

TEST(SweepTest, RunsEveryPointAndWritesSummary) {
  TempDir d;
  SweepSpec s = spec_in(d);
  CountingRunner c;
  SweepOutcome o = run_sweep(s, d.file("out"), 2, c.runner(), true);
  EXPECT_EQ(o.points, 4u);
  EXPECT_EQ(o.ran, 4u);
  EXPECT_EQ(c.ran.size(), 4u);
  for (const SweepPoint& p : expand_sweep(s.axes)) EXPECT_TRUE(point_finished(d.file("out"), p)) << p.name;
  std::ifstream csv(d.file("out/summary.csv"));
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("point,pipelines,cache.banks,samples,cycles", 0), 0u) << header;
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 4);
  EXPECT_TRUE(fs::exists(d.file("out/summary.json")));
}

TEST(SweepTest, ResumeSkipsFinishedPointsAndRedoesDamagedOnes) {
  TempDir d;
  SweepSpec s = spec_in(d);
  const std::string out = d.file("out");
  fs::create_directories(out + "/points");
  std::vector<SweepPoint> points = expand_sweep(s.axes);
  // an earlier, interrupted run finished points 0 and 2, left a temp file for point 1 and a
  // damaged (non-atomic, truncated) report for point 3
  write_json_file(point_report_path(out, points[0]), report_for(s, points[0]));
  write_json_file(point_report_path(out, points[2]), report_for(s, points[2]));
  write_text(point_report_path(out, points[1]) + ".tmp.12345", "{\"totals\": {\"cyc");
  write_text(point_report_path(out, points[3]), "{\"totals\": ");
  CountingRunner c;
  SweepOutcome o = run_sweep(s, out, 1, c.runner(), true);
  EXPECT_EQ(o.skipped, 2u);
  EXPECT_EQ(o.ran, 2u);
  EXPECT_EQ(c.ran, (std::multiset<std::string>{points[1].name, points[3].name}));
  EXPECT_FALSE(fs::exists(point_report_path(out, points[1]) + ".tmp.12345"));
  // the pre-existing reports were not rewritten (sample_report has 1.1e6 cycles; the runner writes 1000*P)
  pb::ReplayReport kept;
  read_json_file(point_report_path(out, points[0]), &kept);
  EXPECT_EQ(kept.totals().cycles(), 1100000u);
  read_json_file(point_report_path(out, points[3]), &kept);
  EXPECT_EQ(kept.totals().cycles(), 2000u);
  // a third run has nothing to do
  CountingRunner again;
  o = run_sweep(s, out, 2, again.runner(), true);
  EXPECT_EQ(o.ran, 0u);
  EXPECT_TRUE(again.ran.empty());
}

TEST(SweepTest, AFailedPointIsRetriedOnTheNextRunOnly) {
  TempDir d;
  SweepSpec s = spec_in(d);
  CountingRunner c;
  c.fail_on = "pipelines-2__cache.banks-3";
  SweepOutcome o = run_sweep(s, d.file("out"), 2, c.runner(), true);
  ASSERT_EQ(o.failures.size(), 1u);
  EXPECT_NE(o.failures[0].find("simulated crash"), std::string::npos);
  EXPECT_EQ(o.ran, 3u);
  CountingRunner retry;
  o = run_sweep(s, d.file("out"), 2, retry.runner(), true);
  EXPECT_EQ(retry.ran, (std::multiset<std::string>{"pipelines-2__cache.banks-3"}));
  EXPECT_TRUE(o.failures.empty());
}

// Issue 18 item 1: a finished point counts only if it was made from the same inputs.
TEST(SweepTest, PointsMadeWithOtherInputsAreRefusedOrReplacedWithForce) {
  TempDir d;
  SweepSpec s = spec_in(d);
  const std::string out = d.file("out");
  CountingRunner first;
  ASSERT_EQ(run_sweep(s, out, 2, first.runner(), true).ran, 4u);
  // the same sweep with the config file's content changed (paper -> hbm2 in the issue)
  write_text(s.config, "name: \"other\"\nsubcube_edge: 4\nclock_mhz: 250\n");
  CountingRunner refused;
  try {
    run_sweep(s, out, 2, refused.runner(), true);
    ADD_FAILURE() << "a directory of points made with another config was reused";
  } catch (const Error& e) {
    EXPECT_EQ(e.file(), out);
    EXPECT_NE(e.problem().find("4 finished point(s) made with other inputs"), std::string::npos) << e.what();
    EXPECT_NE(e.problem().find("another memory config (test, now "), std::string::npos) << e.what();
    EXPECT_NE(e.problem().find("--force"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(refused.ran.empty());
  s.force = true;
  CountingRunner forced;
  SweepOutcome o = run_sweep(s, out, 2, forced.runner(), true);
  EXPECT_EQ(o.ran, 4u);
  EXPECT_EQ(o.replaced, 4u);
  EXPECT_EQ(o.skipped, 0u);
  pb::ReplayReport now;
  read_json_file(point_report_path(out, expand_sweep(s.axes)[0]), &now);
  EXPECT_EQ(now.config().name(), "other");
  // another fidelity, and a trace file that changed under the same name, are refused too
  s.force = false;
  s.fidelity = "analytic";
  EXPECT_THROW(run_sweep(s, out, 1, refused.runner(), true), Error);
  s.fidelity = "timing";
  s.trace_identity = "10 bytes, xxh3 0000000000000001";
  CountingRunner again;
  ASSERT_EQ(run_sweep(s, out, 1, again.runner(), true).ran, 0u);  // no identity recorded yet: points checked alone
  s.trace_identity = "11 bytes, xxh3 0000000000000002";
  try {
    run_sweep(s, out, 1, refused.runner(), true);
    ADD_FAILURE() << "points of another recording were reused";
  } catch (const Error& e) {
    EXPECT_NE(e.problem().find("the trace file changed (10 bytes, xxh3 0000000000000001, now 11 bytes"),
              std::string::npos) << e.what();
  }
  EXPECT_TRUE(refused.ran.empty());
}

// `collect` (after --emit-jobs) merges only point reports made with the manifest's inputs.
TEST(SweepTest, CollectRefusesPointsMadeWithOtherInputs) {
  TempDir d;
  SweepSpec s = spec_in(d);
  write_text(s.trace, "trace bytes");
  s.trace_identity = trace_fingerprint(s.trace);
  const std::string out = d.file("out");
  CountingRunner first;
  ASSERT_EQ(run_sweep(s, out, 2, first.runner(), true).ran, 4u);
  EXPECT_NO_THROW(refuse_points_made_otherwise(out, read_sweep_manifest(out)));
  // one point replayed by a job at another fidelity
  const SweepPoint p = expand_sweep(s.axes)[2];
  pb::ReplayReport r;
  read_json_file(point_report_path(out, p), &r);
  r.set_fidelity("analytic");
  write_json_file(point_report_path(out, p), r);
  try {
    refuse_points_made_otherwise(out, read_sweep_manifest(out));
    ADD_FAILURE() << "collect would merge a point replayed at another fidelity";
  } catch (const Error& e) {
    EXPECT_NE(e.problem().find(p.name + ": fidelity analytic, now timing"), std::string::npos) << e.what();
    EXPECT_NE(e.problem().find("before collecting"), std::string::npos) << e.what();
  }
  r.set_fidelity("timing");
  write_json_file(point_report_path(out, p), r);
  EXPECT_NO_THROW(refuse_points_made_otherwise(out, read_sweep_manifest(out)));
  // the trace recorded again after the jobs were emitted
  write_text(s.trace, "other trace bytes");
  try {
    refuse_points_made_otherwise(out, read_sweep_manifest(out));
    ADD_FAILURE() << "collect would merge points of an earlier recording";
  } catch (const Error& e) {
    EXPECT_NE(e.problem().find("the trace file changed"), std::string::npos) << e.what();
  }
}

// The printed table: one row per point with each varied value, the stall causes as shares of the
// cycles, and a line for the rows left out.
TEST(SweepTest, TableListsPointsAndSaysHowManyAreLeftOut) {
  TempDir d;
  SweepSpec s = spec_in(d);
  std::vector<FinishedPoint> pts;
  for (const SweepPoint& p : expand_sweep(s.axes)) {
    pb::ReplayReport r;
    r.mutable_config()->set_clock_mhz(200);
    r.mutable_totals()->set_cycles(1000);
    r.mutable_totals()->mutable_stall_cycles()->set_bank_wait(250);
    r.mutable_totals()->set_fps(200000);
    pts.push_back({p, r});
  }
  const std::string all = sweep_table_text(s, pts, 10);
  EXPECT_EQ(all.rfind(s.axes[0].field, 0), 0u) << all;
  EXPECT_NE(all.find("bank_wait %"), std::string::npos) << all;
  EXPECT_NE(all.find(" 25 "), std::string::npos) << all;  // 250 of 1000 cycles
  EXPECT_EQ(all.find("more points"), std::string::npos) << all;
  const std::string two = sweep_table_text(s, pts, 2);
  EXPECT_NE(two.find("... and 2 more points (summary.csv has them all)"), std::string::npos) << two;
}

TEST(SweepTest, TraceFingerprintNamesSizeAndContent) {
  TempDir d;
  write_text(d.file("a.trace"), "abc");
  write_text(d.file("b.trace"), "abd");
  EXPECT_EQ(trace_fingerprint(d.file("a.trace")).rfind("3 bytes, xxh3 ", 0), 0u);
  EXPECT_NE(trace_fingerprint(d.file("a.trace")), trace_fingerprint(d.file("b.trace")));
  EXPECT_EQ(trace_fingerprint(d.file("a.trace")), trace_fingerprint(d.file("a.trace")));
  EXPECT_THROW(trace_fingerprint(d.file("missing.trace")), Error);
}

TEST(SweepTest, BadOverrideIsRejectedBeforeAnyRun) {
  TempDir d;
  SweepSpec s = spec_in(d);
  s.axes.push_back(parse_vary("cache.no_such_field=1,2"));
  CountingRunner c;
  EXPECT_THROW(run_sweep(s, d.file("out"), 1, c.runner(), true), Error);
  EXPECT_TRUE(c.ran.empty());
  s.axes = {parse_vary("pipelines=1"), parse_vary("pipelines=2")};
  EXPECT_THROW(run_sweep(s, d.file("out"), 1, c.runner(), true), Error);
}

TEST(SweepTest, EmitJobsPrintsOneReplayCommandPerUnfinishedPointAndCollectMerges) {
  TempDir d;
  SweepSpec s = spec_in(d);
  s.fixed_overrides = {"rdram.request_latency_ns=240"};
  const std::string out = d.file("out");
  std::vector<SweepPoint> points = expand_sweep(s.axes);
  fs::create_directories(out + "/points");
  write_json_file(point_report_path(out, points[0]), report_for(s, points[0]));
  std::vector<std::string> lines = emit_jobs(s, out, "/opt/volmem/replay");
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "/opt/volmem/replay run " + s.trace + " --config " + s.config +
                          " --set rdram.request_latency_ns=240 --set pipelines=1 --set cache.banks=4 --fidelity timing"
                          " --report " + point_report_path(out, points[1]) + " --quiet");
  EXPECT_NE(lines[2].find("--set pipelines=2 --set cache.banks=4"), std::string::npos);
  // the cluster runs the lines; collect merges what finished
  for (size_t i = 1; i < points.size(); ++i) write_json_file(point_report_path(out, points[i]), sample_report());
  SweepSpec read = read_sweep_manifest(out);
  EXPECT_EQ(read.fixed_overrides, s.fixed_overrides);
  ASSERT_EQ(read.axes.size(), 2u);
  EXPECT_EQ(read.axes[1].values, (std::vector<std::string>{"3", "4"}));
  CollectOutcome c = collect_sweep(out, read);
  EXPECT_EQ(c.present, 4u);
  EXPECT_TRUE(c.missing.empty());
  fs::remove(point_report_path(out, points[2]));
  c = collect_sweep(out, read);
  EXPECT_EQ(c.present, 3u);
  EXPECT_EQ(c.missing, (std::vector<std::string>{points[2].name}));
}

TEST(SweepTest, ShellQuoting) {
  EXPECT_EQ(shell_quote("plain/path.trace"), "plain/path.trace");
  EXPECT_EQ(shell_quote("with space"), "'with space'");
  EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
}

}  // namespace
}  // namespace volmem::analysis
