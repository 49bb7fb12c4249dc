// The analytic level from a recorded FRAME_INFO summary equals the same level on the same trace written
// without it (format 1.0: the summary computed on the fly), frame by frame and field by field; the
// report says which source it used; a recorded summary cut for another segment_rows is not used.
#include <gtest/gtest.h>

#include <string>

#include "frame_summary.h"
#include "replay.h"
#include "synthetic_scene.h"
#include "temp_dir.h"
#include "trace_io.h"

namespace volmem {
namespace {

const uint32_t kEdge = 48;

// A copy of `from` whose frames carry the summary for segment_rows.
void copy_with_summary(const std::string& from, const std::string& to, uint32_t segment_rows) {
  TraceReader r(from);
  TraceWriter w(to, r.header());
  for (uint32_t f = 0; f < r.frame_count(); ++f) {
    FrameTrace t = r.read_frame(f, StreamSelection{true, true});
    *t.info.mutable_summary() = compute_frame_summary(t, segment_rows);
    w.add_frame(t, nullptr);
  }
  w.finish();
}

pb::ReplayReport analytic(const std::string& path, const pb::MemoryConfig& config) {
  TraceReader reader(path);
  replay::ReplayOptions o;
  o.threads = 1;
  o.fidelity = replay::Fidelity::kAnalytic;
  return replay::run_replay(reader, config, o);
}

TEST(AnalyticSummary, RecordedAndComputedOnTheFlyAgree) {
  volmem::testing::TempDir tmp;
  const std::string plain = (tmp.path() / "plain.vtr").string(), with = (tmp.path() / "with.vtr").string();
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  testscene::write_synthetic_trace(plain, "marschner-lobb:size=48", dims, 4,
                                   testscene::make_path(testscene::PathKind::kOrbit, true, kEdge, 2, 40));
  copy_with_summary(plain, with, 0);
  for (const char* preset : {"paper", "paper-no-prefetch", "paper-blocking", "ddr4-3200", "paper-segments-128"}) {
    pb::MemoryConfig config = replay::load_memory_config(
        std::string(VOLMEM_SOURCE_DIR) + "/configs/memory/" + preset + ".pbtxt", {});
    // 128 rows would be the whole slice of these 40-row grids, which replays as segment_rows 0 (MODEL.md §1)
    if (config.segment_rows() > 0) config.set_segment_rows(16);
    const pb::ReplayReport a = analytic(plain, config), b = analytic(with, config);
    EXPECT_EQ(a.analytic_summary().rfind("computed on the fly: the trace has no FRAME_INFO summary", 0), 0u)
        << preset << ": " << a.analytic_summary();
    if (config.segment_rows() == 0) {
      EXPECT_EQ(b.analytic_summary(), "recorded") << preset;
    } else {
      EXPECT_EQ(b.analytic_summary().rfind("computed on the fly: the recorded summary is cut for segment_rows 0", 0), 0u)
          << preset << ": " << b.analytic_summary();
    }
    ASSERT_EQ(a.frames_size(), b.frames_size());
    for (int f = 0; f < a.frames_size(); ++f)
      EXPECT_EQ(a.frames(f).SerializeAsString(), b.frames(f).SerializeAsString()) << preset << " frame " << f;
    EXPECT_GT(b.totals().cycles(), b.totals().ideal_cycles()) << preset;
  }
}

}  // namespace
}  // namespace volmem
