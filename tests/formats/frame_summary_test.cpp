// FRAME_INFO summary (formats/frame_summary.h, FORMAT.md §5): its counts on a hand-made frame whose
// answer is known, the round trip through the container, and one clear error per corruption mode.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "frame_summary.h"
#include "status.h"
#include "temp_dir.h"
#include "trace_builder.h"
#include "trace_io.h"

namespace volmem {
namespace {

const uint32_t kDims[3] = {32, 32, 32};

// Slices 0..2, each with two rows of 4 samples stepping one voxel along x (base x = 1..4), y and z fixed
// per row: per run x's even voxel (b+1)>>1 = 1,1,2,2 changes once and its odd voxel b>>1 = 0,1,1,2 twice.
FrameTrace three_slices() {
  FrameBuilder b(0, kDims, 4);
  for (uint32_t slice = 0; slice < 3; ++slice) {
    for (uint32_t v = 0; v < 2; ++v) {
      for (int64_t c = 0; c < 4; ++c) {
        const int64_t x = (1 + c) * kFixedOne;               // base x = 1, 2, 3, 4
        const int64_t y = (2 + 2 * int64_t(v)) * kFixedOne;  // base y = 2 or 4
        const int64_t z = int64_t(2 + 3 * slice) * kFixedOne;  // base z = 2, 5, 8
        b.add_sample(slice, v, c, x, y, z);
      }
    }
  }
  return b.finish();
}

TEST(FrameSummary, CountsOfAKnownFrame) {
  const FrameTrace t = three_slices();
  const pb::FrameSummary s = compute_frame_summary(t, 0);
  ASSERT_EQ(summary_unit_count(s), 3u);
  EXPECT_EQ(s.age_bins(), kSummaryAgeBins);
  for (int w = 0; w < 3; ++w) {
    EXPECT_EQ(s.unit_slice(w), uint32_t(w));
    EXPECT_EQ(s.unit_samples(w), 8u);
    EXPECT_EQ(s.unit_rows(w), 2u);
    EXPECT_EQ(s.unit_runs(w), 2u);
    // x base 1..4 over a run: (b+1)>>1 = 1,1,2,2 (1 change), b>>1 = 0,1,1,2 (2 changes); y and z fixed
    EXPECT_EQ(s.parity_changes(w * 6 + 0), 2u) << w;  // two runs
    EXPECT_EQ(s.parity_changes(w * 6 + 1), 4u) << w;
    for (int a = 2; a < 6; ++a) EXPECT_EQ(s.parity_changes(w * 6 + a), 0u) << w;
  }
  // Footprints: x 1..5 -> sub-cube x 0..1; y 2..3 / 4..5 -> sub-cube y 0 / 1; z 2..3 -> 0, 5..6 -> 1,
  // 8..9 -> 2. Unit 0 needs 4 sub-cubes (z 0), unit 1 4 (z 1), unit 2 4 (z 2): all first needs.
  for (int w = 0; w < 3; ++w) {
    EXPECT_EQ(s.unit_need(w), 4u);
    EXPECT_EQ(s.need_age(w * int(kSummaryAgeBins)), 4u);
  }
  EXPECT_EQ(s.distinct_subcubes(), 12u);
  pb::FrameInfo info = t.info;
  *info.mutable_summary() = s;
  EXPECT_NO_THROW(validate_frame_summary(info, "f.vtr"));
}

TEST(FrameSummary, AgesCountRunsOfConsecutiveUnits) {
  // Every slice samples the same footprint (z fixed): each sub-cube is needed by slices 0, 1, 2, 3,
  // so in unit w all its needs have age w.
  FrameBuilder b(0, kDims, 4);
  for (uint32_t slice = 0; slice < 4; ++slice)
    for (int64_t c = 0; c < 3; ++c) b.add_sample(slice, 0, c, (5 + c) * kFixedOne, 5 * kFixedOne, 5 * kFixedOne);
  const FrameTrace t = b.finish();
  const pb::FrameSummary s = compute_frame_summary(t, 0);
  ASSERT_EQ(summary_unit_count(s), 4u);
  for (int w = 0; w < 4; ++w) {
    EXPECT_EQ(s.unit_need(w), s.unit_need(0));
    EXPECT_EQ(s.need_age(w * int(kSummaryAgeBins) + w), s.unit_need(0)) << w;
    // sample 0 (voxels 5..6 in x) touches sub-cube x 1, sample 2 (7..8) first reaches x 2: two groups
    EXPECT_EQ(s.unit_new_groups(w), w == 0 ? 2u : 0u) << w;
  }
  EXPECT_EQ(s.distinct_subcubes(), s.unit_need(0));
}

TEST(FrameSummary, SegmentsCutUnitsSegmentMajor) {
  FrameBuilder b(0, kDims, 4);
  for (uint32_t slice = 0; slice < 2; ++slice)
    for (uint32_t v = 0; v < 4; ++v) b.add_sample(slice, v, 0, 3 * kFixedOne, (2 + 4 * int64_t(v)) * kFixedOne, 3 * kFixedOne);
  const pb::FrameSummary s = compute_frame_summary(b.finish(), 2);
  ASSERT_EQ(summary_unit_count(s), 4u);  // (seg 0, slice 0), (seg 0, slice 1), (seg 1, slice 0), (seg 1, slice 1)
  const uint32_t slices[4] = {0, 1, 0, 1}, segments[4] = {0, 0, 1, 1};
  for (int w = 0; w < 4; ++w) {
    EXPECT_EQ(s.unit_slice(w), slices[w]);
    EXPECT_EQ(s.unit_segment(w), segments[w]);
    EXPECT_EQ(s.unit_rows(w), 2u);
  }
}

// FrameInfo.segment_summaries: the summary for a segment_rows is chosen by height (the slices' for 0 and
// for segments as tall as the grid), and a segment summary is validated like the slices', with errors
// naming it; its segment_rows must cut the slices and appear once.
TEST(FrameSummary, SegmentSummariesAreChosenByHeightAndValidated) {
  FrameBuilder b(0, kDims, 4);
  for (uint32_t slice = 0; slice < 2; ++slice)
    for (uint32_t v = 0; v < 4; ++v) b.add_sample(slice, v, 0, 3 * kFixedOne, (2 + 4 * int64_t(v)) * kFixedOne, 3 * kFixedOne);
  const FrameTrace t = b.finish();
  pb::FrameInfo good = t.info;
  good.mutable_geometry()->set_grid_height(4);
  *good.mutable_summary() = compute_frame_summary(t, 0);
  *good.add_segment_summaries() = compute_frame_summary(t, 2);
  EXPECT_NO_THROW(validate_frame_summary(good, "f.vtr"));
  EXPECT_EQ(recorded_summary_for(good, 0), &good.summary());
  EXPECT_EQ(recorded_summary_for(good, 2), &good.segment_summaries(0));
  EXPECT_EQ(recorded_summary_for(good, 4), &good.summary());  // one segment holds every row
  EXPECT_EQ(recorded_summary_for(good, 100), &good.summary());
  EXPECT_EQ(recorded_summary_for(good, 1), nullptr);
  EXPECT_EQ(recorded_summary_for(good, 3), nullptr);
  EXPECT_FALSE(segments_cut_slices(good, 0));
  EXPECT_TRUE(segments_cut_slices(good, 3));
  EXPECT_FALSE(segments_cut_slices(good, 4));

  struct Case {
    const char* place;
    std::function<void(pb::FrameInfo&)> corrupt;
  };
  const Case cases[] = {
      {"segment_summaries[0].segment_rows", [&](pb::FrameInfo& i) { i.mutable_segment_summaries(0)->set_segment_rows(4); }},
      {"segment_summaries[0].segment_rows", [&](pb::FrameInfo& i) { i.mutable_segment_summaries(0)->set_segment_rows(0); }},
      {"segment_summaries[1].segment_rows", [&](pb::FrameInfo& i) { *i.add_segment_summaries() = i.segment_summaries(0); }},
      {"segment_summaries[0].unit_rows", [&](pb::FrameInfo& i) { i.mutable_segment_summaries(0)->mutable_unit_rows()->RemoveLast(); }},
      {"segment_summaries[0].unit_segment", [&](pb::FrameInfo& i) { i.mutable_segment_summaries(0)->clear_unit_segment(); }},
      {"segment_summaries[0].unit_samples", [&](pb::FrameInfo& i) { i.mutable_segment_summaries(0)->set_unit_samples(0, 9); }},
  };
  for (const Case& c : cases) {
    pb::FrameInfo bad = good;
    c.corrupt(bad);
    try {
      validate_frame_summary(bad, "f.vtr");
      ADD_FAILURE() << c.place << ": corruption not detected";
    } catch (const Error& e) {
      EXPECT_EQ(e.place(), std::string("frame 0: ") + c.place) << e.what();
    }
  }
}

TEST(FrameSummary, SurvivesTheContainer) {
  volmem::testing::TempDir tmp;
  const std::string path = (tmp.path() / "s.vtr").string();
  FrameTrace t = three_slices();
  *t.info.mutable_summary() = compute_frame_summary(t, 0);
  pb::TraceHeader h;
  h.mutable_volume()->set_dim_x(kDims[0]);
  h.mutable_volume()->set_dim_y(kDims[1]);
  h.mutable_volume()->set_dim_z(kDims[2]);
  h.mutable_renderer()->set_subcube_edge(4);
  h.add_levels("subcube");
  h.add_levels("voxel");
  h.set_frame_count(1);
  {
    TraceWriter w(path, h);
    w.add_frame(t, nullptr);
    w.finish();
  }
  TraceReader r(path);
  EXPECT_EQ(r.header().format_minor(), kFormatMinor);
  const pb::FrameInfo info = r.read_frame_info(0);
  ASSERT_TRUE(info.has_summary());
  EXPECT_EQ(info.summary().SerializeAsString(), t.info.summary().SerializeAsString());
  EXPECT_LT(info.summary().ByteSizeLong(), 3u * 64);  // bytes per unit, not per sub-cube
}

// One corruption per field: the error names the frame and the summary field.
TEST(FrameSummary, EveryCorruptionIsAClearError) {
  const FrameTrace t = three_slices();
  pb::FrameInfo good = t.info;
  *good.mutable_summary() = compute_frame_summary(t, 0);
  struct Case {
    const char* field;
    std::function<void(pb::FrameSummary&)> corrupt;
  };
  const Case cases[] = {
      {"age_bins", [](pb::FrameSummary& s) { s.set_age_bins(0); }},
      {"age_bins", [](pb::FrameSummary& s) { s.set_age_bins(65); }},
      {"unit_slice", [](pb::FrameSummary& s) { s.add_unit_slice(9); }},
      {"unit_segment", [](pb::FrameSummary& s) { s.add_unit_segment(0); }},
      {"unit_rows", [](pb::FrameSummary& s) { s.mutable_unit_rows()->RemoveLast(); }},
      {"unit_touches", [](pb::FrameSummary& s) { s.add_unit_touches(1); }},
      {"unit_need", [](pb::FrameSummary& s) { s.mutable_unit_need()->RemoveLast(); }},
      {"unit_new_groups", [](pb::FrameSummary& s) { s.mutable_unit_new_groups()->RemoveLast(); }},
      {"need_age", [](pb::FrameSummary& s) { s.add_need_age(0); }},
      {"need_stride", [](pb::FrameSummary& s) { s.add_need_stride(0); }},
      {"parity_changes", [](pb::FrameSummary& s) { s.add_parity_changes(0); }},
      {"unit_runs", [](pb::FrameSummary& s) { s.clear_unit_runs(); }},
      {"unit_samples", [](pb::FrameSummary& s) { s.set_unit_samples(1, 9); }},       // sum != sample_count
      {"unit_samples", [](pb::FrameSummary& s) { s.set_unit_samples(1, 1); }},       // fewer samples than rows
      {"unit_rows", [](pb::FrameSummary& s) { s.set_unit_rows(0, 8); s.set_unit_runs(0, 8); }},  // > row_count
      {"unit_need", [](pb::FrameSummary& s) { s.set_unit_need(0, 1000); }},
      {"need_age", [](pb::FrameSummary& s) { s.set_need_age(1, 1); }},
      {"unit_new_groups", [](pb::FrameSummary& s) { s.set_unit_new_groups(0, 0); }},
      {"need_stride", [](pb::FrameSummary& s) { s.set_need_stride(0, 7); }},
      {"parity_changes", [](pb::FrameSummary& s) { s.set_parity_changes(0, 9); }},
      {"unit_runs", [](pb::FrameSummary& s) { s.set_unit_runs(0, 1); }},
      {"unit_touches", [](pb::FrameSummary& s) { s.set_unit_touches(0, s.unit_touches(0) + 1); }},
      {"distinct_subcubes", [](pb::FrameSummary& s) { s.set_distinct_subcubes(13); }},
  };
  for (const Case& c : cases) {
    pb::FrameInfo bad = good;
    c.corrupt(*bad.mutable_summary());
    try {
      validate_frame_summary(bad, "f.vtr");
      ADD_FAILURE() << c.field << ": corruption not detected";
    } catch (const Error& e) {
      EXPECT_EQ(e.file(), "f.vtr");
      EXPECT_EQ(e.place(), std::string("frame 0: summary.") + c.field) << e.what();
      EXPECT_FALSE(e.problem().empty());
    }
  }
}

}  // namespace
}  // namespace volmem
