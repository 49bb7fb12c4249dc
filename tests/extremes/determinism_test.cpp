// Determinism (issue 7 item 5), through the real CLIs: a trace is byte-identical across runs and render
// thread counts (including the features that cut rays into runs and the shadow light buffer carried
// across slice barriers), and a replay report is identical across runs and replay thread counts once
// the wall-clock fields (replay_speed) are cleared, at every fidelity level.
#include "extremes_util.h"
#include "json_io.h"
#include "report.pb.h"

namespace extremes {
namespace {

std::string record(const TempDir& dir, const std::string& name, const std::string& threads,
                   const std::vector<std::string>& extra) {
  const std::string out = dir.file(name + ".trace");
  std::vector<std::string> argv = {kTracegen, "record", "--volume", "marschner-lobb:size=33", "--path",
                                   "orbit:frames=3,elevation=35", "--image", "40x36", "--threads", threads,
                                   "--out", out, "--quiet"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  const CliResult r = run_cli(argv);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return out;
}

class TraceDeterminism : public ::testing::TestWithParam<std::vector<std::string>> {};
TEST_P(TraceDeterminism, ByteIdenticalAcrossRunsAndThreads) {
  TempDir dir;
  const std::string a = read_all(record(dir, "a", "1", GetParam()));
  const std::string b = read_all(record(dir, "b", "1", GetParam()));
  const std::string c = read_all(record(dir, "c", "2", GetParam()));
  const std::string d = read_all(record(dir, "d", "3", GetParam()));
  ASSERT_GT(a.size(), 1000u);
  EXPECT_TRUE(a == b) << "two runs with one thread differ";
  EXPECT_TRUE(a == c) << "--threads 1 and --threads 2 differ";
  EXPECT_TRUE(a == d) << "--threads 1 and --threads 3 differ";
}
INSTANTIATE_TEST_SUITE_P(Extremes, TraceDeterminism,
                         ::testing::Values(std::vector<std::string>{},
                                           std::vector<std::string>{"--early-termination", "--termination-alpha", "0.6",
                                                                    "--space-leaping"},
                                           std::vector<std::string>{"--shadows", "--early-termination"}),
                         [](const auto& info) {
                           return info.index == 0 ? std::string("plain")
                                                  : info.index == 1 ? std::string("termination_and_leaping")
                                                                    : std::string("shadows");
                         });

std::string report_without_wall_clock(const std::string& path) {
  volmem::pb::ReplayReport rep;
  volmem::read_json_file(path, &rep);
  rep.clear_replay_speed();
  return volmem::to_json(rep);
}

class ReportDeterminism : public ::testing::TestWithParam<std::string> {};
TEST_P(ReportDeterminism, IdenticalAcrossRunsAndThreads) {
  static TempDir dir;
  static const std::string trace = record(dir, "r", "2", {});
  const std::string fidelity = GetParam();
  auto run = [&](const std::string& name, const std::string& threads, const std::vector<std::string>& extra) {
    const std::string out = dir.file(fidelity + "_" + name + ".json");
    std::vector<std::string> argv = {kReplay, "run", trace, "--config", memory_config("paper"), "--fidelity", fidelity,
                                     "--threads", threads, "--report", out, "--quiet"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    const CliResult r = run_cli(argv);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return out;
  };
  const std::string a = report_without_wall_clock(run("a", "1", {}));
  EXPECT_EQ(a, report_without_wall_clock(run("b", "1", {}))) << "two runs differ";
  EXPECT_EQ(a, report_without_wall_clock(run("c", "2", {}))) << "--threads 1 and 2 differ";
  EXPECT_EQ(a, report_without_wall_clock(run("d", "3", {}))) << "--threads 1 and 3 differ";
  EXPECT_NE(a.find("\"cycles\""), std::string::npos);
  // One frame on two threads: the timing level adds a sample-generator thread (MODEL.md §10.2).
  EXPECT_EQ(report_without_wall_clock(run("one1", "1", {"--frames", "1:2"})),
            report_without_wall_clock(run("one2", "2", {"--frames", "1:2"})))
      << "one frame, --threads 1 and 2 differ";
  // Frames are independent (MODEL.md §1): replaying frames 1..2 alone gives the same per-frame figures.
  volmem::pb::ReplayReport full, part;
  volmem::read_json_file(run("full", "2", {}), &full);
  volmem::read_json_file(run("part", "2", {"--frames", "1:3"}), &part);
  ASSERT_EQ(full.frames_size(), 3);
  ASSERT_EQ(part.frames_size(), 2);
  for (int i = 0; i < 2; ++i) {
    volmem::pb::FrameStats x = full.frames(i + 1), y = part.frames(i);
    EXPECT_EQ(volmem::to_json(x), volmem::to_json(y)) << "frame " << i + 1;
  }
}
INSTANTIATE_TEST_SUITE_P(Extremes, ReportDeterminism, ::testing::Values("data", "timing", "subcube", "analytic"));

}  // namespace
}  // namespace extremes
