// Interrupted writes (issue 7 item 7): a `tracegen record` and an `analysis sweep` killed with SIGKILL
// mid-way leave no file that looks complete under the output name (only temporary files), and the next
// run succeeds (the sweep resumes and completes the missing points).
#include <chrono>
#include <thread>

#include "extremes_util.h"
#include "json_io.h"
#include "report.pb.h"

namespace extremes {
namespace {

// Waits until pred() holds or the timeout passes; true if it held.
template <class Pred>
bool wait_for(Pred pred, double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!pred()) {
    if (seconds_since(t0) > seconds) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

TEST(Interrupted, KilledRecordLeavesNoTraceAndTheNextRunSucceeds) {
  TempDir dir;
  const std::string out = dir.file("slow.trace");
  // A slow scene: many frames of a 96^3 volume, so the kill lands while frames are being written.
  const pid_t pid = spawn_cli({kTracegen, "record", "--volume", "marschner-lobb:size=96", "--path",
                               "orbit:frames=400", "--image", "96x96", "--out", out, "--quiet"},
                              dir.file("log"));
  const bool started = wait_for([&] {
    for (const std::string& f : files_with_prefix(dir.path(), "slow.trace.tmp"))
      if (fs::file_size(f) > 20000) return true;  // header and some frames written
    return false;
  }, 60);
  ::kill(pid, SIGKILL);
  EXPECT_EQ(wait_exit_code(pid), 128 + SIGKILL);
  ASSERT_TRUE(started) << "the recording never started writing: " << read_all(dir.file("log"));
  EXPECT_FALSE(fs::exists(out)) << "a killed recording left a file under the final name";
  EXPECT_FALSE(files_with_prefix(dir.path(), "slow.trace.tmp").empty()) << "the partial data should be in a temp file";
  // The next run (a short one) succeeds and writes a complete trace; the stale temp file is ignored.
  const CliResult r = run_cli({kTracegen, "record", "--volume", "marschner-lobb:size=16", "--path", "orbit:frames=2",
                               "--image", "16x16", "--out", out, "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  volmem::TraceReader reader(out);
  EXPECT_FALSE(reader.index_recovered());
  EXPECT_EQ(reader.frame_count(), 2u);
}

TEST(Interrupted, KilledSweepLeavesOnlyCompleteReportsAndResumes) {
  TempDir dir;
  const std::string trace = dir.file("t.trace");
  ASSERT_EQ(run_cli({kTracegen, "record", "--volume", "marschner-lobb:size=48", "--path", "orbit:frames=6", "--image",
                     "64x64", "--out", trace, "--quiet"}).exit_code, 0);
  const std::string sweep = dir.file("sweep");
  const std::vector<std::string> argv = {kAnalysis, "sweep", "--trace", trace, "--config", memory_config("paper"),
                                         "--vary", "rdram.request_latency_ns=50,100,150,200,250,300,350,400",
                                         "--fidelity", "data", "--jobs", "1", "--out", sweep, "--quiet"};
  const pid_t pid = spawn_cli(argv, dir.file("log"));
  const bool some = wait_for([&] {
    return fs::is_directory(sweep + "/points") && !files_with_prefix(sweep + "/points", "rdram").empty();
  }, 60);
  ::kill(pid, SIGKILL);
  wait_exit_code(pid);
  ASSERT_TRUE(some) << read_all(dir.file("log"));
  // Every file that looks like a point report is a complete report.
  size_t finished = 0;
  for (const auto& e : fs::directory_iterator(sweep + "/points")) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".json") continue;
    volmem::pb::ReplayReport rep;
    EXPECT_NO_THROW(volmem::read_json_file(e.path().string(), &rep)) << name << " is half-written";
    EXPECT_GT(rep.totals().samples(), 0u) << name;
    ++finished;
  }
  EXPECT_LT(finished, 8u) << "the kill came too late to interrupt anything";
  // Resume: the finished points are skipped, the rest run, and all 8 end up complete.
  const CliResult r = run_cli(argv);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  size_t complete = 0;
  for (const auto& e : fs::directory_iterator(sweep + "/points")) {
    if (e.path().extension() != ".json") {
      ADD_FAILURE() << "left over after the resumed sweep: " << e.path();
      continue;
    }
    volmem::pb::ReplayReport rep;
    volmem::read_json_file(e.path().string(), &rep);
    ++complete;
  }
  EXPECT_EQ(complete, 8u);
}

}  // namespace
}  // namespace extremes
