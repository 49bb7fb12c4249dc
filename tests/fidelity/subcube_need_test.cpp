// The subcube level on recorded Need lists (format 1.2, replay/MODEL.md §8 S1) against the same level
// on the sub-cube stream of the same frames: exactly the same report with one pipeline (nothing is
// estimated: a unit is one chunk), close with more (the first reads in later chunks are interpolated
// between a sub-cube's first and last touching rows); the report says which source it used, and the
// configs that need the stream (demand fetch, segment_rows > 0) keep it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "engine_frame.h"
#include "frame_summary.h"
#include "need_lists.h"
#include "replay.h"
#include "subcube_level.h"
#include "synthetic_scene.h"
#include "temp_dir.h"
#include "trace_io.h"

namespace volmem {
namespace {

const uint32_t kEdge = 48;

pb::ReplayReport subcube(const std::string& path, const pb::MemoryConfig& config) {
  TraceReader reader(path);
  replay::ReplayOptions o;
  o.threads = 1;
  o.fidelity = replay::Fidelity::kSubcube;
  return replay::run_replay(reader, config, o);
}

pb::MemoryConfig preset(const char* name) {
  return replay::load_memory_config(std::string(VOLMEM_SOURCE_DIR) + "/configs/memory/" + name + ".pbtxt", {});
}

TEST(SubcubeNeed, RecordedListsAgreeWithTheStream) {
  volmem::testing::TempDir tmp;
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  double worst = 0;
  for (const testscene::SceneCase& scene : testscene::scene_cases()) {
    const std::string plain = (tmp.path() / (scene.name + ".plain.vtr")).string(),
                      with = (tmp.path() / (scene.name + ".vtr")).string();
    testscene::write_synthetic_trace(plain, "marschner-lobb:size=48", dims, 4,
                                     testscene::make_path(scene.kind, scene.perspective, kEdge, 2, 40));
    testscene::copy_as_recorded(plain, with);
    for (const char* preset_name : {"paper-1-pipeline", "paper-1-pipeline+oracle", "paper", "paper+oracle", "hbm2",
                                    "paper-no-postcache", "paper-blocking"}) {
      const std::string full = preset_name, base = full.substr(0, full.find('+'));
      pb::MemoryConfig config = preset(base.c_str());
      if (base != full) config.mutable_prefetch()->set_mode(pb::PrefetchConfig::ORACLE);  // Need(w) from the lists too
      const char* name = preset_name;
      const pb::ReplayReport a = subcube(plain, config), b = subcube(with, config);
      const std::string where = std::string(name) + " on " + scene.name;
      // a 1.2 file written without the summary (and without the lists): TheReportSaysWhyTheStreamWasReplayed
      EXPECT_EQ(a.subcube_need(),
                "computed from the sub-cube stream: the trace has no FRAME_INFO summary (the Need lists' work units are its units)")
          << where;
      EXPECT_EQ(b.subcube_need(), "recorded") << where;
      ASSERT_EQ(a.frames_size(), b.frames_size());
      if (config.pipelines() == 1) {  // no interpolation: the very same replay
        for (int f = 0; f < a.frames_size(); ++f)
          EXPECT_EQ(a.frames(f).SerializeAsString(), b.frames(f).SerializeAsString()) << where << " frame " << f;
        continue;
      }
      // same fills' sub-cubes and samples; first reads in later chunks estimated
      EXPECT_EQ(a.totals().samples(), b.totals().samples()) << where;
      EXPECT_EQ(a.totals().subcubes_touched(), b.totals().subcubes_touched()) << where;
      const double e = std::fabs(double(b.totals().cycles()) - double(a.totals().cycles())) / double(a.totals().cycles());
      worst = std::max(worst, e);
      EXPECT_LE(e, 0.01) << where << ": recorded " << b.totals().cycles() << ", stream " << a.totals().cycles();
    }
  }
  std::printf("worst cycles difference recorded vs stream, P > 1: %.3f %%\n", 100 * worst);
}

// The events themselves, unit by unit: identical with one chunk; with two and four chunks, the steps
// of the sub-cubes whose first read falls in a later chunk are interpolated, and stay close.
TEST(SubcubeNeed, EventsFromTheListsMatchTheStreamsFirstTouches) {
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  for (const testscene::SceneCase& scene : testscene::scene_cases()) {
    FrameTrace t = testscene::synthetic_frame(0, dims, 4, testscene::make_path(scene.kind, scene.perspective, kEdge, 1, 40)[0]);
    *t.info.mutable_summary() = compute_frame_summary(t, 0);
    compute_need_lists(t);
    FrameTrace lists = t;  // the rows dropped, as the reader leaves them
    lists.rows.clear();
    lists.touches.clear();
    lists.has_subcubes = false;
    const std::vector<replay::WorkUnit> units = replay::make_work_units(t, 0),
                                        from_summary = replay::make_work_units_from_summary(lists);
    ASSERT_EQ(units.size(), from_summary.size()) << scene.name;
    for (uint32_t P : {1u, 2u, 4u}) {
      replay::FirstTouchSteps stream;
      replay::NeedListSteps recorded;
      std::vector<replay::SubcubeEvent> a, b;
      uint64_t events = 0, same = 0, off = 0;
      for (size_t w = 0; w < units.size(); ++w) {
        ASSERT_EQ(units[w].samples, from_summary[w].samples);
        ASSERT_EQ(units[w].rows, from_summary[w].rows);
        ASSERT_EQ(units[w].slice, from_summary[w].slice);
        const uint64_t L = (units[w].samples + P - 1) / P;
        stream.build(t, units[w], L, false, &a);
        recorded.build(lists, uint32_t(w), L, &b);
        ASSERT_EQ(a.size(), b.size()) << scene.name << " unit " << w;
        std::map<uint64_t, uint64_t> step_of;
        for (const replay::SubcubeEvent& e : a) step_of[e.id] = e.step;
        for (size_t i = 0; i < b.size(); ++i) {
          ASSERT_TRUE(i == 0 || b[i - 1].step < b[i].step || (b[i - 1].step == b[i].step && b[i - 1].id < b[i].id));
          const uint64_t want = step_of.at(b[i].id);
          same += want == b[i].step;
          off += want > b[i].step ? want - b[i].step : b[i].step - want;
          if (P == 1) { EXPECT_EQ(a[i].id, b[i].id) << scene.name << " unit " << w; }
        }
        events += b.size();
      }
      if (P == 1) { EXPECT_EQ(same, events) << scene.name; }
      // measured on these scenes: at P = 2 97.7-99.8 % of the steps exact, mean |error| <= 0.05 steps;
      // at P = 4 94.0-99.6 %, mean <= 0.14 steps (the interpolated later-chunk reads)
      EXPECT_GE(double(same), (P == 2 ? 0.97 : 0.93) * double(events)) << scene.name << " P " << P;
      EXPECT_LE(double(off) / double(events), P == 2 ? 0.1 : 0.25) << scene.name << " P " << P;
      std::printf("%-28s P %u: %llu events, %llu with the stream's step, mean |step error| %.3f\n", scene.name.c_str(), P,
                  (unsigned long long)events, (unsigned long long)same, double(off) / double(events));
    }
  }
}

// The trace at `from` with a row without samples after every third row (same slice and scanline, as a
// renderer that drops a terminated ray's row part may record it): the counts and hashes refilled by
// the writer.
void copy_with_empty_rows(const std::string& from, const std::string& to) {
  TraceReader r(from);
  TraceWriter w(to, r.header());
  for (uint32_t f = 0; f < r.frame_count(); ++f) {
    FrameTrace t = r.read_frame(f, StreamSelection{true, true});
    FrameVector<RowRecord> rows;
    for (size_t i = 0; i < t.rows.size(); ++i) {
      rows.push_back(t.rows[i]);
      if (i % 3 != 2) continue;
      RowRecord empty = t.rows[i];
      empty.sample_count = 0;
      empty.touch_begin += empty.touch_count;
      empty.touch_count = 0;
      empty.run_begin += empty.run_count;
      empty.run_count = 0;
      rows.push_back(empty);
    }
    t.rows = rows;
    t.info.clear_row_count();
    t.info.clear_subcube_hash();
    t.info.clear_voxel_hash();
    w.add_frame(t, nullptr);
  }
  w.finish();
}

// A row without samples is no row of a work unit on either path: the units from the stream and from the
// FRAME_INFO summary agree on the rows (and so on the row length of the read estimate, MODEL.md §8), and
// the replay is the one of the trace without those rows.
TEST(SubcubeNeed, RowsWithoutSamplesAreNoRowsOfAUnit) {
  volmem::testing::TempDir tmp;
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  const std::string plain = (tmp.path() / "plain.vtr").string(), holes = (tmp.path() / "holes.vtr").string(),
                    recorded = (tmp.path() / "holes.recorded.vtr").string();
  testscene::write_synthetic_trace(plain, "marschner-lobb:size=48", dims, 4,
                                   testscene::make_path(testscene::PathKind::kOrbit, true, kEdge, 2, 40));
  copy_with_empty_rows(plain, holes);
  testscene::copy_as_recorded(holes, recorded);
  {
    TraceReader r(holes);
    FrameTrace t = r.read_frame(0, StreamSelection{true, false});
    ASSERT_GT(t.rows.size(), TraceReader(plain).read_frame(0, StreamSelection{true, false}).rows.size());
    *t.info.mutable_summary() = compute_frame_summary(t, 0);
    const std::vector<replay::WorkUnit> units = replay::make_work_units(t, 0),
                                        from_summary = replay::make_work_units_from_summary(t);
    ASSERT_EQ(units.size(), from_summary.size());
    for (size_t w = 0; w < units.size(); ++w) EXPECT_EQ(units[w].rows, from_summary[w].rows) << "unit " << w;
  }
  for (const char* name : {"paper-1-pipeline", "paper"}) {
    const pb::MemoryConfig config = preset(name);
    const pb::ReplayReport base = subcube(plain, config), stream = subcube(holes, config),
                           lists = subcube(recorded, config);
    EXPECT_EQ(lists.subcube_need(), "recorded") << name;
    EXPECT_EQ(stream.totals().SerializeAsString(), base.totals().SerializeAsString()) << name;
    if (config.pipelines() == 1) {
      EXPECT_EQ(lists.totals().SerializeAsString(), stream.totals().SerializeAsString()) << name;
    }
  }
}

// The trace at `from` with each frame's summary and Need lists as `edit` leaves them (it receives the
// frame decoded, without either).
void copy_edited(const std::string& from, const std::string& to, const std::function<void(uint32_t, FrameTrace&)>& edit) {
  TraceReader r(from);
  TraceWriter w(to, r.header());
  for (uint32_t f = 0; f < r.frame_count(); ++f) {
    FrameTrace t = r.read_frame(f, StreamSelection{true, true});
    t.info.clear_summary();
    edit(f, t);
    w.add_frame(t, nullptr);
  }
  w.finish();
}

// Why the stream was replayed, per frame: a file before 1.2, a 1.2 file whose writer left the lists out,
// frames without a FRAME_INFO summary or with one cut for segments; and the SUBCUBE chunk is then read
// once per frame (the lists are not looked for where the answer is known beforehand).
TEST(SubcubeNeed, TheReportSaysWhyTheStreamWasReplayed) {
  const pb::MemoryConfig config = preset("paper");
  const std::string stream = "computed from the sub-cube stream: ";
  auto replay = [&](const std::string& path, uint64_t* subcube_chunks_read) {
    TraceReader reader(path);
    replay::ReplayOptions o;
    o.threads = 1;
    o.fidelity = replay::Fidelity::kSubcube;
    const pb::ReplayReport rep = replay::run_replay(reader, config, o);
    *subcube_chunks_read = reader.counters().chunks_read[size_t(ChunkKind::kSubcube)].load();
    return rep;
  };
  uint64_t reads = 0;
  {
    const std::string old = std::string(VOLMEM_SOURCE_DIR) + "/tests/data/ci/scene.trace";
    const TraceReader r(old);
    ASSERT_LT(r.header().format_minor(), 2u);
    const pb::ReplayReport rep = replay(old, &reads);
    EXPECT_EQ(rep.subcube_need(), stream + "the trace has no Need lists (recorded before format 1.2)");
    EXPECT_EQ(reads, r.frame_count());
  }
  volmem::testing::TempDir tmp;
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  const std::string plain = (tmp.path() / "plain.vtr").string();
  testscene::write_synthetic_trace(plain, "marschner-lobb:size=48", dims, 4,
                                   testscene::make_path(testscene::PathKind::kOrbit, true, kEdge, 2, 40));
  struct Case {
    const char* name;
    std::function<void(uint32_t, FrameTrace&)> edit;
    std::string want;
    uint64_t subcube_reads;  // of the 2 frames' SUBCUBE chunks
  };
  const Case cases[] = {
      {"summary, no lists", [](uint32_t, FrameTrace& t) { *t.info.mutable_summary() = compute_frame_summary(t, 0); },
       "the trace has no Need lists (the writer left them out)", 4},  // read for the lists, then the stream
      {"lists, no summary", [](uint32_t, FrameTrace& t) { compute_need_lists(t); },
       "the trace has no FRAME_INFO summary (the Need lists' work units are its units)", 2},
      {"lists, summary cut for segments",
       [](uint32_t, FrameTrace& t) {
         *t.info.mutable_summary() = compute_frame_summary(t, 8);
         compute_need_lists(t);
       },
       "the trace has a FRAME_INFO summary cut for segments (the Need lists are cut for slices)", 2},
      {"frame 0 recorded, frame 1 without lists",
       [](uint32_t f, FrameTrace& t) {
         *t.info.mutable_summary() = compute_frame_summary(t, 0);
         if (f == 0) compute_need_lists(t);
       },
       "1 of 2 frames have no Need lists (the writer left them out)", 3},
      {"frame 0 recorded, frame 1 without a summary",
       [](uint32_t f, FrameTrace& t) {
         if (f == 0) *t.info.mutable_summary() = compute_frame_summary(t, 0);
         compute_need_lists(t);
       },
       "1 of 2 frames have no FRAME_INFO summary (the Need lists' work units are its units)", 2},
  };
  for (const Case& c : cases) {
    const std::string path = (tmp.path() / "edited.vtr").string();
    copy_edited(plain, path, c.edit);
    const pb::ReplayReport rep = replay(path, &reads);
    EXPECT_EQ(rep.subcube_need(), stream + c.want) << c.name;
    EXPECT_EQ(reads, c.subcube_reads) << c.name;
  }
}

TEST(SubcubeNeed, DemandFetchAndSegmentsKeepTheStream) {
  volmem::testing::TempDir tmp;
  const uint32_t dims[3] = {kEdge, kEdge, kEdge};
  const std::string plain = (tmp.path() / "plain.vtr").string(), with = (tmp.path() / "with.vtr").string();
  testscene::write_synthetic_trace(plain, "marschner-lobb:size=48", dims, 4,
                                   testscene::make_path(testscene::PathKind::kOrbit, true, kEdge, 1, 40));
  testscene::copy_as_recorded(plain, with);
  const pb::ReplayReport none = subcube(with, preset("paper-no-prefetch"));
  EXPECT_EQ(none.subcube_need(), "computed from the sub-cube stream: demand fetch (prefetch NONE) replays every row touch");
  EXPECT_EQ(none.totals().SerializeAsString(), subcube(plain, preset("paper-no-prefetch")).totals().SerializeAsString());
  pb::MemoryConfig segments = preset("paper-segments-128");
  segments.set_segment_rows(16);  // these grids are 40 rows tall
  const pb::ReplayReport seg = subcube(with, segments);
  EXPECT_EQ(seg.subcube_need().rfind("computed from the sub-cube stream: segment_rows is 16", 0), 0u) << seg.subcube_need();
  // a segment at least as tall as the slice is the slice (MODEL.md §1): the lists serve, and the replay is
  // the slice replay
  const pb::ReplayReport whole = subcube(with, preset("paper-segments-128")), slices = subcube(with, preset("paper"));
  EXPECT_EQ(whole.subcube_need(), "recorded");
  EXPECT_EQ(whole.totals().SerializeAsString(), slices.totals().SerializeAsString());
  EXPECT_EQ(whole.config().segment_rows(), 128u);  // the config asked for is echoed
}

}  // namespace
}  // namespace volmem
