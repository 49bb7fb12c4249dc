// The per-work-unit profile through the real CLIs: `replay run --profile` (its units sum to the frame's
// totals for several presets, with and without segments; timing and data give the same profile; without
// the flag the report is unchanged; analytic refuses it) and `analysis profile` (a PNG, its .dat and a
// .gp that reruns from its directory; bad input refused with exit 2).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <google/protobuf/util/message_differencer.h>

#include "json_io.h"
#include "report.pb.h"
#include "test_util.h"

namespace volmem {
namespace {

namespace fs = std::filesystem;
using analysis::testing::TempDir;

struct Cli {
  int exit_code = -1;
  std::string output;  // stdout + stderr
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

Cli run(const std::vector<std::string>& argv) {
  std::string cmd;
  for (const std::string& a : argv) cmd += quote(a) + " ";
  cmd += "2>&1 </dev/null";
  Cli r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

using volmem::testing::read_all;

std::string preset(const std::string& name) { return std::string(VOLMEM_SOURCE_DIR) + "/configs/memory/" + name + ".pbtxt"; }

// One small scene for the whole binary: Shepp-Logan 48^3, 2-frame orbit, 96x96.
struct Scene {
  TempDir dir;
  std::string trace;
  Scene() {
    trace = dir.file("small.trace");
    Cli r = run({TRACEGEN_BIN, "record", "--volume", "shepp-logan:size=48", "--path", "orbit:frames=2", "--image",
                 "96x96", "--out", trace, "--quiet"});
    if (r.exit_code != 0) throw std::runtime_error("tracegen record failed: " + r.output);
  }
  static Scene& get() {
    static Scene s;
    return s;
  }
};

struct Case {
  std::string name;                 // test label and report file stem
  std::string preset;
  std::vector<std::string> sets;
  bool segmented;
};

const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"paper", "paper", {}, false},
      {"no-prefetch", "paper-no-prefetch", {}, false},
      {"segments-128", "paper-segments-128", {}, true},
      {"segments-24", "paper-segments-128", {"segment_rows=24"}, true},  // several segments per slice
      {"blocking", "paper-blocking", {}, false},
      {"one-pipeline", "paper-1-pipeline", {}, false},
      {"no-postcache", "paper-no-postcache", {}, false},
      {"conventional-dram", "conventional-dram", {}, false},
  };
  return c;
}

// Replays the scene; returns the report (the run must succeed).
pb::ReplayReport replay(const Case& c, const std::string& fidelity, bool profile, std::string* json_path = nullptr) {
  Scene& s = Scene::get();
  const std::string out = s.dir.file(c.name + "-" + fidelity + (profile ? "-profile" : "") + ".json");
  std::vector<std::string> argv = {REPLAY_BIN, "run", s.trace, "--config", preset(c.preset), "--fidelity", fidelity,
                                   "--report", out, "--quiet", "--threads", "2"};
  for (const std::string& set : c.sets) argv.insert(argv.end(), {"--set", set});
  if (profile) argv.push_back("--profile");
  Cli r = run(argv);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  pb::ReplayReport rep;
  read_json_file(out, &rep);
  if (json_path) *json_path = out;
  return rep;
}

uint64_t stall_sum(const pb::StallCycles& s) {
  return s.demand_miss() + s.bank_wait() + s.write_block() + s.bandwidth() + s.port_contention();
}

// Every frame's units sum to the frame's totals; returns the number of units over all frames.
size_t expect_sums_match(const pb::ReplayReport& r, const Case& c, const std::string& fidelity) {
  SCOPED_TRACE(c.name + " " + fidelity);
  EXPECT_GT(r.frames_size(), 0);
  size_t units = 0;
  for (const pb::FrameStats& f : r.frames()) {
    SCOPED_TRACE("frame " + std::to_string(f.frame()));
    EXPECT_TRUE(f.has_profile());
    EXPECT_GT(f.profile().units_size(), 1);
    uint64_t cycles = 0, samples = 0, ideal = 0, fills = 0, rotations = 0;
    pb::StallCycles st;
    std::map<std::pair<uint32_t, uint32_t>, int> seen;  // (segment, slice) -> count
    for (int i = 0; i < f.profile().units_size(); ++i) {
      const pb::WorkUnitProfile& u = f.profile().units(i);
      EXPECT_EQ(u.unit(), uint32_t(i));
      EXPECT_EQ(u.has_segment(), c.segmented);
      EXPECT_GT(u.samples(), 0u);
      EXPECT_GE(u.cycles(), stall_sum(u.stall_cycles()));
      EXPECT_GE(u.cycles(), u.ideal_cycles());
      ++seen[{u.segment(), u.slice()}];
      cycles += u.cycles();
      samples += u.samples();
      ideal += u.ideal_cycles();
      fills += u.subcube_fills();
      rotations += u.bank_rotations();
      st.set_demand_miss(st.demand_miss() + u.stall_cycles().demand_miss());
      st.set_bank_wait(st.bank_wait() + u.stall_cycles().bank_wait());
      st.set_write_block(st.write_block() + u.stall_cycles().write_block());
      st.set_bandwidth(st.bandwidth() + u.stall_cycles().bandwidth());
      st.set_port_contention(st.port_contention() + u.stall_cycles().port_contention());
    }
    for (const auto& [key, n] : seen) EXPECT_EQ(n, 1) << "work unit (segment " << key.first << ", slice " << key.second << ") twice";
    EXPECT_EQ(cycles, f.cycles());
    EXPECT_EQ(samples, f.samples());
    EXPECT_EQ(ideal, f.ideal_cycles());
    EXPECT_EQ(fills, f.subcube_fills());
    EXPECT_EQ(rotations, f.bank_rotations());
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(st, f.stall_cycles()))
        << "units: " << st.ShortDebugString() << "\nframe: " << f.stall_cycles().ShortDebugString();
    units += size_t(f.profile().units_size());
  }
  EXPECT_FALSE(r.totals().has_profile());
  return units;
}

TEST(ReplayProfile, UnitsSumToFrameTotalsForPresets) {
  uint64_t stalled = 0, fills = 0, rotations = 0;
  std::map<std::string, size_t> units;
  for (const Case& c : cases()) {
    const pb::ReplayReport r = replay(c, "timing", true);
    units[c.name] = expect_sums_match(r, c, "timing");
    for (const pb::FrameStats& f : r.frames()) {
      stalled += stall_sum(f.stall_cycles());
      fills += f.subcube_fills();
      rotations += f.bank_rotations();
    }
  }
  // the check means something: the scene stalls, fills and rotates
  EXPECT_GT(stalled, 0u);
  EXPECT_GT(fills, 0u);
  EXPECT_GT(rotations, 0u);
  // segments of 24 rows split the 96-row image's slices
  EXPECT_GT(units["segments-24"], units["paper"]);
}

TEST(ReplayProfile, SubcubeLevelUnitsSumToFrameTotals) {
  for (const Case& c : cases())
    if (c.name == "paper" || c.name == "no-prefetch" || c.name == "segments-24") expect_sums_match(replay(c, "subcube", true), c, "subcube");
}

TEST(ReplayProfile, TimingAndDataGiveTheSameProfile) {
  for (const Case& c : cases()) {
    if (c.name != "paper" && c.name != "no-prefetch" && c.name != "segments-24" && c.name != "blocking") continue;
    SCOPED_TRACE(c.name);
    const pb::ReplayReport t = replay(c, "timing", true), d = replay(c, "data", true);
    ASSERT_EQ(t.frames_size(), d.frames_size());
    for (int i = 0; i < t.frames_size(); ++i) {
      ASSERT_TRUE(t.frames(i).has_profile());
      std::string diff;
      google::protobuf::util::MessageDifferencer md;
      md.ReportDifferencesToString(&diff);
      EXPECT_TRUE(md.Compare(t.frames(i).profile(), d.frames(i).profile())) << "frame " << i << ":\n" << diff;
    }
  }
}

TEST(ReplayProfile, WithoutTheFlagTheReportIsUnchanged) {
  for (const Case& c : cases()) {
    if (c.name != "paper" && c.name != "segments-24") continue;
    SCOPED_TRACE(c.name);
    std::string plain_path, prof_path;
    pb::ReplayReport plain = replay(c, "timing", false, &plain_path);
    pb::ReplayReport prof = replay(c, "timing", true, &prof_path);
    const std::string plain_text = read_all(plain_path);
    EXPECT_EQ(plain_text.find("\"profile\""), std::string::npos);
    EXPECT_EQ(plain_text.find("\"units\""), std::string::npos);
    EXPECT_NE(read_all(prof_path).find("\"profile\""), std::string::npos);
    for (const pb::FrameStats& f : plain.frames()) EXPECT_FALSE(f.has_profile());
    // The file is exactly the report written back (so the bytes are those of the message) ...
    EXPECT_EQ(plain_text, to_json(plain) + (to_json(plain).back() == '\n' ? "" : "\n"));
    // ... and the message equals the profiled run's with its profiles removed (wall-clock speed aside).
    for (pb::FrameStats& f : *prof.mutable_frames()) f.clear_profile();
    *prof.mutable_replay_speed() = plain.replay_speed();
    std::string diff;
    google::protobuf::util::MessageDifferencer md;
    md.ReportDifferencesToString(&diff);
    EXPECT_TRUE(md.Compare(plain, prof)) << diff;
    EXPECT_EQ(to_json(plain), to_json(prof));
  }
}

TEST(ReplayProfile, AnalyticRefusesTheFlag) {
  Scene& s = Scene::get();
  Cli r = run({REPLAY_BIN, "run", s.trace, "--config", preset("paper"), "--fidelity", "analytic", "--profile", "--quiet"});
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_EQ(r.output.rfind("error: ", 0), 0u) << r.output;
  EXPECT_NE(r.output.find("--profile"), std::string::npos) << r.output;
  Cli help = run({REPLAY_BIN, "run", "--help"});
  EXPECT_NE(help.output.find("--profile"), std::string::npos) << help.output;
}

bool is_png(const std::string& path) {
  const std::string b = read_all(path);
  return b.size() > 8 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
}

TEST(AnalysisProfile, WritesPngDatAndRerunnableScript) {
  const Case& c = cases()[3];  // segments-24
  std::string json;
  const pb::ReplayReport r = replay(c, "timing", true, &json);
  ASSERT_EQ(r.frames_size(), 2);
  TempDir out;
  const std::string dir = out.file("plots");
  Cli a = run({ANALYSIS_BIN, "profile", json, "--out", dir, "--frame", "1"});
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const std::string png = dir + "/profile_frame1.png", dat = dir + "/profile_frame1.dat", gp = dir + "/profile_frame1.gp";
  EXPECT_TRUE(is_png(png)) << a.output;
  EXPECT_GT(fs::file_size(png), 1000u);
  // one line per work unit after the two comment lines
  const std::string d = read_all(dat);
  size_t lines = 0;
  for (char ch : d) lines += ch == '\n';
  EXPECT_EQ(lines, size_t(r.frames(1).profile().units_size()) + 2);
  // relative paths only: rerun the script from its directory
  const std::string script = read_all(gp);
  EXPECT_EQ(script.find(dir), std::string::npos) << script;
  EXPECT_EQ(script.find(out.str()), std::string::npos) << script;
  fs::remove(png);
  Cli re = run({"sh", "-c", "cd " + quote(dir) + " && gnuplot profile_frame1.gp"});
  EXPECT_EQ(re.exit_code, 0) << re.output;
  EXPECT_TRUE(is_png(png));
  for (const auto& e : fs::directory_iterator(dir))  // no temporaries left behind
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  // the summary names the frame and lists the worst units
  EXPECT_NE(a.output.find("frame 1"), std::string::npos) << a.output;
  EXPECT_NE(a.output.find("worst work units"), std::string::npos) << a.output;
  // default frame: the report's first
  Cli a0 = run({ANALYSIS_BIN, "profile", json, "--out", dir});
  EXPECT_EQ(a0.exit_code, 0) << a0.output;
  EXPECT_TRUE(is_png(dir + "/profile_frame0.png"));
}

void expect_refusal(const std::vector<std::string>& argv, const std::string& file, const std::string& what) {
  Cli r = run(argv);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_EQ(r.output.rfind("error: " + file + ": ", 0), 0u) << r.output;
  EXPECT_NE(r.output.find(what), std::string::npos) << r.output;
}

TEST(AnalysisProfile, RefusesBadInputWithExit2) {
  TempDir out;
  const std::string dir = out.file("plots");
  // missing file
  const std::string missing = out.file("missing.json");
  expect_refusal({ANALYSIS_BIN, "profile", missing, "--out", dir}, missing, "cannot open");
  // not JSON
  const std::string junk = out.file("junk.json");
  analysis::testing::write_text(junk, "not json\n");
  expect_refusal({ANALYSIS_BIN, "profile", junk, "--out", dir}, junk, "bad JSON");
  // a report without a profile
  std::string plain;
  replay(cases()[0], "timing", false, &plain);
  expect_refusal({ANALYSIS_BIN, "profile", plain, "--out", dir}, plain, "no per-work-unit profile");
  // frame out of range
  std::string prof;
  pb::ReplayReport r = replay(cases()[0], "timing", true, &prof);
  expect_refusal({ANALYSIS_BIN, "profile", prof, "--out", dir, "--frame", "7"}, prof, "--frame 7");
  // a profile that does not add up to its frame
  r.mutable_frames(0)->mutable_profile()->mutable_units(1)->set_cycles(r.frames(0).profile().units(1).cycles() + 1);
  const std::string bad = out.file("bad.json");
  write_json_file(bad, r);
  expect_refusal({ANALYSIS_BIN, "profile", bad, "--out", dir, "--frame", "0"}, bad, "cycles sum to");
  // a report without frames
  pb::ReplayReport empty;
  const std::string none = out.file("none.json");
  write_json_file(none, empty);
  expect_refusal({ANALYSIS_BIN, "profile", none, "--out", dir}, none, "no frames");
  EXPECT_FALSE(fs::exists(dir + "/profile_frame0.png"));
}

}  // namespace
}  // namespace volmem
