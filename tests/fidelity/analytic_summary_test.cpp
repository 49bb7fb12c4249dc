// The analytic level from a recorded FRAME_INFO summary equals the same level on the same trace written
// without it (format 1.0: the summary computed on the fly), frame by frame and field by field; the
// report says which source it used; a segmented config uses the segment summary recorded for its
// segment_rows (or the slices' when a segment holds the whole grid), and computes one it lacks.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "frame_summary.h"
#include "replay.h"
#include "synthetic_scene.h"
#include "temp_dir.h"
#include "trace_io.h"

namespace volmem {
namespace {

const uint32_t kEdge = 48;

// A copy of `from` whose frames carry the slices' summary and the segment summaries for `segments`.
void copy_with_summary(const std::string& from, const std::string& to, const std::vector<uint32_t>& segments = {}) {
  TraceReader r(from);
  TraceWriter w(to, r.header());
  for (uint32_t f = 0; f < r.frame_count(); ++f) {
    FrameTrace t = r.read_frame(f, StreamSelection{true, true});
    *t.info.mutable_summary() = compute_frame_summary(t, 0);
    for (const uint32_t rows : segments) *t.info.add_segment_summaries() = compute_frame_summary(t, rows);
    w.add_frame(t, nullptr);
  }
  w.finish();
}

// A `frames`-frame orbit of a kEdge^3 Marschner-Lobb volume written into tmp as plain.vtr: its path.
std::string orbit_trace(const volmem::testing::TempDir& tmp, uint32_t frames) {
  const std::string plain = (tmp.path() / "plain.vtr").string();
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  testscene::write_synthetic_trace(plain, "marschner-lobb:size=48", dims, 4,
                                   testscene::make_path(testscene::PathKind::kOrbit, true, kEdge, frames, 40));
  return plain;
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
  const std::string plain = orbit_trace(tmp, 2), with = (tmp.path() / "with.vtr").string();
  copy_with_summary(plain, with, {16});
  const uint32_t grid_height = TraceReader(plain).read_frame_info(0).geometry().grid_height();
  ASSERT_GT(grid_height, 16u);
  struct Run {
    const char* preset;
    std::vector<std::string> set;
  };
  const Run runs[] = {{"paper", {}},
                      {"paper-no-prefetch", {}},
                      {"paper-blocking", {}},
                      {"ddr4-3200", {}},
                      {"paper-segments-128", {}},                                        // >= grid height: slices
                      {"paper", {"segment_rows=16"}},                                    // a recorded segment summary
                      {"paper", {"segment_rows=8"}},                                     // none recorded: on the fly
                      {"paper", {"segment_rows=" + std::to_string(grid_height)}}};       // one segment: slices
  for (const Run& run : runs) {
    const std::string preset = run.preset + (run.set.empty() ? "" : " " + run.set[0]);
    const pb::MemoryConfig config = replay::load_memory_config(
        std::string(VOLMEM_SOURCE_DIR) + "/configs/memory/" + run.preset + ".pbtxt", run.set);
    const pb::ReplayReport a = analytic(plain, config), b = analytic(with, config);
    EXPECT_EQ(a.analytic_summary().rfind("computed on the fly: the trace has no FRAME_INFO summary", 0), 0u)
        << preset << ": " << a.analytic_summary();
    if (config.segment_rows() == 8) {
      EXPECT_EQ(b.analytic_summary(),
                "computed on the fly: no recorded summary is cut for segment_rows 8 (recorded: 0, 16)")
          << preset;
    } else {
      EXPECT_EQ(b.analytic_summary(), "recorded") << preset;
    }
    ASSERT_EQ(a.frames_size(), b.frames_size());
    for (int f = 0; f < a.frames_size(); ++f)
      EXPECT_EQ(a.frames(f).SerializeAsString(), b.frames(f).SerializeAsString()) << preset << " frame " << f;
    EXPECT_GT(b.totals().cycles(), b.totals().ideal_cycles()) << preset;
  }
}

// read_frame_info(frame, with_summary, segment_rows) parses only the summaries asked for; the other
// cuts keep their place and height, and the chosen one is the whole recorded cut.
TEST(AnalyticSummary, FrameInfoReadsOnlyTheSummariesAskedFor) {
  volmem::testing::TempDir tmp;
  const std::string plain = orbit_trace(tmp, 1), with = (tmp.path() / "with.vtr").string();
  copy_with_summary(plain, with, {16, 8});
  TraceReader r(with);
  const pb::FrameInfo full = r.read_frame_info(0);
  ASSERT_EQ(full.segment_summaries_size(), 2);
  ASSERT_GT(full.segment_summaries(1).unit_samples_size(), 0);
  for (const uint32_t rows : {0u, 8u, 16u, 32u}) {
    for (const bool with_summary : {false, true}) {
      SCOPED_TRACE("segment_rows " + std::to_string(rows) + (with_summary ? " with summary" : ""));
      const pb::FrameInfo part = r.read_frame_info(0, with_summary, rows);
      EXPECT_EQ(part.has_summary(), with_summary);
      if (with_summary) { EXPECT_EQ(part.summary().SerializeAsString(), full.summary().SerializeAsString()); }
      EXPECT_EQ(part.geometry().SerializeAsString(), full.geometry().SerializeAsString());
      EXPECT_EQ(part.sample_count(), full.sample_count());
      EXPECT_EQ(part.subcube_hash(), full.subcube_hash());
      ASSERT_EQ(part.segment_summaries_size(), 2);
      for (int i = 0; i < 2; ++i) {
        const pb::FrameSummary& cut = part.segment_summaries(i);
        EXPECT_EQ(cut.segment_rows(), full.segment_summaries(i).segment_rows());
        if (cut.segment_rows() == rows) {
          EXPECT_EQ(cut.SerializeAsString(), full.segment_summaries(i).SerializeAsString());
        } else {
          EXPECT_EQ(cut.unit_samples_size(), 0);
        }
      }
      if (rows == 8 || rows == 16) {  // what the analytic level picks for that config is the whole cut
        const pb::FrameSummary* picked = recorded_summary_for(part, rows);
        ASSERT_NE(picked, nullptr);
        EXPECT_EQ(picked->SerializeAsString(), recorded_summary_for(full, rows)->SerializeAsString());
      }
    }
  }
}

}  // namespace
}  // namespace volmem
