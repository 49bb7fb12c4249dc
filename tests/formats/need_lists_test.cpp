// Need lists (formats/need_lists.h, FORMAT.md §5 "Need lists", format 1.2): the entries of a hand-made
// frame whose answer is known, agreement with a brute-force reading of the stream, the round trip
// through the container (read without decoding any stream, and invisible to the stream reader), a
// damaged trailer caught, and one clear error per corruption mode, on the writer's side and on the
// reader's (files crafted with valid checksums, as a hostile or buggy writer would make them).
#include <gtest/gtest.h>
#include <xxhash.h>
#include <zstd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <string>

#include "chunk_format.h"
#include "frame_summary.h"
#include "need_lists.h"
#include "status.h"
#include "synthetic_scene.h"
#include "temp_dir.h"
#include "trace_builder.h"
#include "trace_io.h"
#include "trace.pb.h"
#include "trace_wire.h"

namespace volmem {
namespace {

const uint32_t kDims[3] = {32, 32, 32};

// Slice 0: three rows of 4 samples along x (base x = 1..4: sub-cube x 0, then x 1 from sample 2 on,
// whose footprint 3..4 reaches voxel 4), y base 2 (sub-cube y 0), z base 2 (z 0); row 1 moves to y base 6
// (footprint 6..7: y 1). Slice 1: one row like slice 0's first.
FrameTrace known_frame() {
  FrameBuilder b(0, kDims, 4);
  const int64_t ys[3] = {2, 6, 2};
  for (uint32_t v = 0; v < 3; ++v)
    for (int64_t c = 0; c < 4; ++c) b.add_sample(0, v, c, (1 + c) * kFixedOne, ys[v] * kFixedOne, 2 * kFixedOne);
  for (int64_t c = 0; c < 4; ++c) b.add_sample(1, 0, c, (1 + c) * kFixedOne, 2 * kFixedOne, 2 * kFixedOne);
  FrameTrace t = b.finish();
  *t.info.mutable_summary() = compute_frame_summary(t, 0);
  return t;
}

TEST(NeedLists, EntriesOfAKnownFrame) {
  FrameTrace t = known_frame();
  compute_need_lists(t);
  ASSERT_TRUE(t.has_need);
  ASSERT_EQ(t.need_units.size(), 2u);
  EXPECT_EQ(t.need_units[0].slice, 0u);
  EXPECT_EQ(t.need_units[1].slice, 1u);
  // ids x + 8 (y + 8 z) on the 8^3 grid. Slice 0: sub-cube 0 (x 0, y 0) at ordinal 0 of rows 0 and 2
  // (unit ordinals 0 and 8), sub-cube 1 (x 1) at sample 2 of rows 0 and 2 (2 and 10); row 1 touches
  // 8 (y 1) at 4 and 9 at 6.
  ASSERT_EQ(t.need_units[0].entry_count, 4u);
  const NeedEntry* e = &t.need[t.need_units[0].entry_begin];
  const uint64_t id[4] = {0, 1, 8, 9}, first[4] = {0, 2, 4, 6}, last[4] = {8, 8, 0, 0};
  const uint32_t span[4] = {2, 2, 0, 0};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(e[k].id, id[k]) << k;
    EXPECT_EQ(e[k].first, first[k]) << k;
    EXPECT_EQ(e[k].row_span, span[k]) << k;
    EXPECT_EQ(e[k].last, last[k]) << k;
  }
  ASSERT_EQ(t.need_units[1].entry_count, 2u);
  EXPECT_EQ(t.need[t.need_units[1].entry_begin + 1].first, 2u);
  EXPECT_NO_THROW(validate_need_lists(t, t.info, 512, "f.vtr"));
}

// Brute force from the stream: per (unit, id) the first unit ordinal, and the first and last touching rows.
void expect_matches_stream(const FrameTrace& t, const FrameTrace& lists) {
  ASSERT_TRUE(lists.has_need);
  size_t unit = 0, r = 0;
  while (r < t.rows.size()) {
    const uint32_t slice = t.rows[r].slice;
    struct Seen {
      uint64_t first, last_first;
      uint32_t first_row, last_row;
    };
    std::map<uint64_t, Seen> seen;
    std::vector<uint64_t> order;
    uint64_t ord = 0;
    uint32_t row = 0;
    for (; r < t.rows.size() && t.rows[r].slice == slice; ++r, ++row) {
      const RowRecord& rec = t.rows[r];
      for (uint32_t k = 0; k < rec.touch_count; ++k) {
        const SubcubeTouch& touch = t.touches[rec.touch_begin + k];
        auto [it, fresh] = seen.try_emplace(touch.id, Seen{ord + touch.ordinal, ord + touch.ordinal, row, row});
        if (fresh) order.push_back(touch.id);
        if (it->second.last_row != row) it->second.last_row = row, it->second.last_first = ord + touch.ordinal;
      }
      ord += rec.sample_count;
    }
    ASSERT_LT(unit, lists.need_units.size());
    const NeedUnit& u = lists.need_units[unit++];
    EXPECT_EQ(u.slice, slice);
    ASSERT_EQ(u.entry_count, order.size()) << "slice " << slice;
    for (uint32_t k = 0; k < u.entry_count; ++k) {
      const NeedEntry& e = lists.need[u.entry_begin + k];
      const Seen& s = seen.at(order[k]);
      EXPECT_EQ(e.id, order[k]);
      EXPECT_EQ(e.first, s.first);
      EXPECT_EQ(e.row_span, s.last_row - s.first_row);
      EXPECT_EQ(e.last, s.last_first - s.first);
    }
  }
  EXPECT_EQ(unit, lists.need_units.size());
}

pb::TraceHeader header_for(const uint32_t dims[3]) {
  pb::TraceHeader h;
  h.mutable_volume()->set_dim_x(dims[0]);
  h.mutable_volume()->set_dim_y(dims[1]);
  h.mutable_volume()->set_dim_z(dims[2]);
  h.mutable_renderer()->set_subcube_edge(4);
  h.add_levels("subcube");
  h.add_levels("voxel");
  return h;
}

// A `frames`-frame fly-through of a 40^3 Marschner-Lobb volume written into tmp as plain.vtr: its path.
std::string fly_through_trace(const volmem::testing::TempDir& tmp, uint32_t frames) {
  const std::string path = (tmp.path() / "plain.vtr").string();
  const uint32_t dims[3] = {40, 40, 40};
  testscene::write_synthetic_trace(path, "marschner-lobb:size=40", dims, 4,
                                   testscene::make_path(testscene::PathKind::kFlyThrough, true, 40, frames, 32));
  return path;
}

TEST(NeedLists, RecordedListsReadBackWithoutAStreamAndEqualTheStream) {
  volmem::testing::TempDir tmp;
  const std::string plain = fly_through_trace(tmp, 2), path = (tmp.path() / "need.vtr").string();
  testscene::copy_as_recorded(plain, path);
  TraceReader r(path);
  EXPECT_EQ(r.header().format_minor(), kFormatMinor);
  for (uint32_t f = 0; f < r.frame_count(); ++f) {
    FrameTrace lists;
    ASSERT_TRUE(r.read_frame_need_lists(f, lists));
    EXPECT_TRUE(lists.rows.empty());
    EXPECT_FALSE(lists.has_subcubes);
    const FrameTrace t = r.read_frame(f, StreamSelection{true, false});  // the stream reader skips the lists
    EXPECT_FALSE(t.has_need);
    expect_matches_stream(t, lists);
    r.read_frame_into(f, StreamSelection{true, false}, lists);  // reusing the frame drops its lists
    EXPECT_FALSE(lists.has_need);
    EXPECT_TRUE(lists.need.empty() && lists.need_units.empty());
  }
  // read_frame_need_lists decompressed no stream chunk, only the lists (and the FRAME_INFO chunks)
  TraceReader fresh(path);
  FrameTrace lists;
  ASSERT_TRUE(fresh.read_frame_need_lists(0, lists));
  EXPECT_EQ(fresh.counters().chunks_decompressed[size_t(ChunkKind::kSubcube)].load(), 0u);
  EXPECT_EQ(fresh.counters().chunks_decompressed[size_t(ChunkKind::kVoxel)].load(), 0u);
  EXPECT_EQ(fresh.counters().need_lists_decompressed.load(), 1u);
  // a trace without them: false, the caller reads the stream
  TraceReader old(plain);
  EXPECT_FALSE(old.read_frame_need_lists(0, lists));
  EXPECT_FALSE(lists.has_need);
}

// One scratch kept across frames of different sizes (its per-sub-cube array grows inside a frame, its
// stamps from earlier frames must not count as this frame's), and frames whose Need vectors hold a
// recycled frame's stale entries: each frame gets exactly its stream's lists.
TEST(NeedLists, AKeptScratchAndRecycledVectorsGiveEachFrameItsOwnLists) {
  volmem::testing::TempDir tmp;
  TraceReader r(fly_through_trace(tmp, 3));
  ASSERT_GE(r.frame_count(), 3u);
  NeedListsScratch scratch;
  FrameTrace small = known_frame();  // ids below 10: the array starts small and grows in later frames
  compute_need_lists(small, &scratch);
  std::vector<NeedEntry> stale(5000, NeedEntry{7, 7, 7, 7});
  for (uint32_t pass = 0; pass < 2; ++pass)
    for (uint32_t f = 0; f < r.frame_count(); ++f) {
      FrameTrace t = r.read_frame(f, StreamSelection{true, false});
      t.need.assign(stale.begin(), stale.end());  // as a recycled frame's vectors
      t.need_units.assign(3, NeedUnit{9, 9, 9});
      compute_need_lists(t, &scratch);
      expect_matches_stream(t, t);
      FrameTrace fresh = r.read_frame(f, StreamSelection{true, false});
      compute_need_lists(fresh);
      ASSERT_EQ(t.need.size(), fresh.need.size());
    }
  FrameTrace again = known_frame();
  compute_need_lists(again, &scratch);
  expect_matches_stream(again, again);
}

// compute_need_lists' summary (the record path's: one pass for both) is compute_frame_summary's cut for
// slices, byte for byte: with and without the voxel stream, frame after frame with one kept scratch (whose
// stamps from earlier frames must not count as this frame's history) and on the hand-made frame.
TEST(NeedLists, TheSummaryFromTheSamePassIsTheFrameSummary) {
  volmem::testing::TempDir tmp;
  TraceReader r(fly_through_trace(tmp, 3));
  ASSERT_GE(r.frame_count(), 3u);
  NeedListsScratch scratch;
  uint64_t compared = 0;
  for (const bool voxels : {true, false})
    for (uint32_t pass = 0; pass < 2; ++pass)
      for (uint32_t f = 0; f < r.frame_count(); ++f) {
        FrameTrace t = r.read_frame(f, StreamSelection{true, voxels});
        t.info.clear_summary();  // as the recorder has it: no summary yet
        const pb::FrameSummary expected = compute_frame_summary(t, 0);
        pb::FrameSummary got;
        got.add_unit_slice(99);  // cleared first
        compute_need_lists(t, &scratch, &got);
        ASSERT_EQ(got.SerializeAsString(), expected.SerializeAsString()) << "frame " << f << " voxels " << voxels;
        EXPECT_EQ(got.parity_changes_size() > 0, voxels);
        ASSERT_GT(expected.distinct_subcubes(), 0u);
        compared += got.unit_slice_size();
        FrameTrace lists_only = r.read_frame(f, StreamSelection{true, voxels});
        lists_only.info.clear_summary();
        compute_need_lists(lists_only);
        ASSERT_EQ(lists_only.need.size(), t.need.size());
        for (size_t i = 0; i < t.need.size(); ++i) {
          ASSERT_EQ(lists_only.need[i].id, t.need[i].id);
          ASSERT_EQ(lists_only.need[i].first, t.need[i].first);
          ASSERT_EQ(lists_only.need[i].last, t.need[i].last);
          ASSERT_EQ(lists_only.need[i].row_span, t.need[i].row_span);
        }
      }
  EXPECT_GT(compared, 30u);
  FrameTrace known = known_frame();
  const pb::FrameSummary expected = known.info.summary();
  known.info.clear_summary();
  pb::FrameSummary got;
  compute_need_lists(known, &scratch, &got);
  EXPECT_EQ(got.SerializeAsString(), expected.SerializeAsString());
}

// add_frame_with_need_lists (the recorder's: the lists, the slice summary and the segment cuts computed
// on the writer's second thread while it encodes the streams) writes the file that computing them first
// and add_frame(kComputed) writes, byte for byte, and leaves them in the caller's frame; a frame whose
// sub-cube stream is absent gets none. Fails if the job's results are dropped, reordered or raced.
TEST(NeedLists, TheWriterComputingTheListsWritesTheSameFile) {
  volmem::testing::TempDir tmp;
  TraceReader r(fly_through_trace(tmp, 3));
  ASSERT_GE(r.frame_count(), 3u);
  const std::vector<uint32_t> cuts = {4, 1000};  // 1000 is above the grid: no cut (segments_cut_slices)
  const std::string first = (tmp.path() / "first.vtr").string(), inside = (tmp.path() / "inside.vtr").string();
  {
    TraceWriter a(first, r.header()), b(inside, r.header());
    NeedListsScratch scratch_a, scratch_b;
    for (uint32_t f = 0; f < r.frame_count(); ++f) {
      FrameTrace t = r.read_frame(f, StreamSelection{true, true});
      t.info.clear_summary();  // as the recorder has it
      t.info.clear_subcube_hash();
      t.info.clear_voxel_hash();
      FrameTrace u = t;
      pb::FrameSummary summary;
      compute_need_lists(t, &scratch_a, &summary);
      *t.info.mutable_summary() = summary;
      for (const uint32_t rows : cuts)
        if (segments_cut_slices(t.info, rows)) *t.info.add_segment_summaries() = compute_frame_summary(t, rows);
      a.add_frame(t, nullptr, TraceWriter::NeedListsFrom::kComputed);
      b.add_frame_with_need_lists(u, nullptr, scratch_b, cuts);
      EXPECT_FALSE(u.has_need);  // the lists went straight into the file
      EXPECT_TRUE(u.need.empty());
      EXPECT_EQ(u.info.SerializeAsString(), t.info.SerializeAsString()) << "frame " << f;
      EXPECT_EQ(u.info.segment_summaries_size(), 1);
      ASSERT_GT(t.need.size(), 0u);
    }
    a.finish();
    b.finish();
  }
  std::ifstream fa(first, std::ios::binary), fb(inside, std::ios::binary);
  const std::string bytes_a{std::istreambuf_iterator<char>(fa), {}}, bytes_b{std::istreambuf_iterator<char>(fb), {}};
  EXPECT_GT(bytes_a.size(), 1000u);
  EXPECT_TRUE(bytes_a == bytes_b);
  TraceReader back(inside);
  FrameTrace lists;
  EXPECT_TRUE(back.read_frame_need_lists(1, lists));
  EXPECT_EQ(back.read_frame_info(1).segment_summaries_size(), 1);

  // Without the sub-cube stream: no lists, no summary.
  pb::TraceHeader voxels_only = r.header();
  voxels_only.clear_levels();
  voxels_only.add_levels("voxel");
  TraceWriter c((tmp.path() / "voxels.vtr").string(), voxels_only);
  NeedListsScratch scratch_c;
  FrameTrace v = r.read_frame(0, StreamSelection{false, true});
  v.info.clear_summary();
  v.info.clear_voxel_hash();
  c.add_frame_with_need_lists(v, nullptr, scratch_c, cuts);
  EXPECT_FALSE(v.has_need);
  EXPECT_FALSE(v.info.has_summary());
}

// compute_encoded_need_lists (the recorder's: unit by unit into the wire form) gives encode_need_lists's
// bytes after compute_need_lists, and the same summary: frame after frame with one kept scratch (its
// columns and unit buffer reused, its stamps from earlier frames not this frame's history), with and
// without the voxel stream, and on the hand-made frame; the frame itself is left unchanged.
TEST(NeedLists, EncodedListsAreTheEncodingOfTheComputedLists) {
  volmem::testing::TempDir tmp;
  TraceReader r(fly_through_trace(tmp, 3));
  ASSERT_GE(r.frame_count(), 3u);
  NeedListsScratch kept, kept_plain;
  uint64_t bytes = 0;
  auto expect_same = [&](FrameTrace t, const std::string& what) {
    t.info.clear_summary();
    FrameTrace plain = t;
    pb::FrameSummary summary_plain, summary_encoded;
    compute_need_lists(plain, &kept_plain, &summary_plain);
    std::string expected, got = "stale bytes";
    trace_detail::encode_need_lists(plain, expected);
    compute_encoded_need_lists(t, &kept, &summary_encoded, got);
    ASSERT_EQ(got, expected) << what;
    EXPECT_EQ(summary_encoded.SerializeAsString(), summary_plain.SerializeAsString()) << what;
    EXPECT_FALSE(t.has_need);
    EXPECT_TRUE(t.need.empty() && t.need_units.empty());
    bytes += got.size();
  };
  for (uint32_t pass = 0; pass < 2; ++pass)
    for (const bool voxels : {true, false})
      for (uint32_t f = 0; f < r.frame_count(); ++f)
        expect_same(r.read_frame(f, StreamSelection{true, voxels}), "frame " + std::to_string(f));
  expect_same(known_frame(), "the hand-made frame");
  EXPECT_GT(bytes, 1000u);
}

// Lists handed over as computed (NeedListsFrom::kComputed) skip the writer's check in release builds
// only; a damaged list still never gets past a reader.
TEST(NeedLists, ComputedListsAreStillCheckedByEveryReader) {
  FrameTrace t = known_frame();
  compute_need_lists(t);
  t.need[0].id = 512;  // outside the 8^3 grid
  volmem::testing::TempDir tmp;
  const std::string path = (tmp.path() / "c.vtr").string();
  bool written = false;
  try {
    TraceWriter w(path, header_for(kDims));
    w.add_frame(t, nullptr, TraceWriter::NeedListsFrom::kComputed);
    w.finish();
    written = true;
  } catch (const Error& e) {  // a debug build checks computed lists too
    EXPECT_NE(std::string(e.what()).find("frame 0: need.entry_id"), std::string::npos) << e.what();
  }
#ifdef NDEBUG
  EXPECT_TRUE(written);
#endif
  if (written) {
    TraceReader r(path);
    FrameTrace lists;
    try {
      r.read_frame_need_lists(0, lists);
      FAIL() << "the reader accepted a sub-cube outside the grid";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("frame 0: need.entry_id"), std::string::npos) << e.what();
    }
  }
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(NeedLists, ADamagedTrailerIsCaughtByThePayloadChecksum) {
  volmem::testing::TempDir tmp;
  const std::string path = (tmp.path() / "n.vtr").string();
  FrameTrace t = known_frame();
  compute_need_lists(t);
  {
    TraceWriter w(path, header_for(kDims));
    w.add_frame(t, nullptr);
    w.finish();
  }
  uint64_t end = 0;
  {
    TraceReader r(path);
    for (const ChunkLocation& c : r.chunks())
      if (c.kind == ChunkKind::kSubcube) end = c.offset + kChunkHeaderBytes + c.stored_bytes;
  }
  std::string bytes = slurp(path);
  bytes[size_t(end - 2)] ^= 0x10;  // inside the Need lists' zstd frame, the chunk's last bytes
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
  TraceReader r(path);
  FrameTrace lists;
  try {
    r.read_frame_need_lists(0, lists);
    FAIL() << "damage not detected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("payload checksum mismatch"), std::string::npos) << e.what();
  }
  EXPECT_THROW(r.read_frame(0, StreamSelection{true, false}), Error);  // every reader refuses the chunk
}

// One corruption per mode: the writer refuses it (it validates as the reader does), naming the frame
// and the field.
TEST(NeedLists, EveryCorruptionIsAClearError) {
  FrameTrace good = known_frame();
  compute_need_lists(good);
  struct Case {
    const char* field;
    std::function<void(FrameTrace&)> corrupt;
  };
  const Case cases[] = {
      {"unit_slice", [](FrameTrace& t) { t.need_units[1].slice = 0; }},  // not increasing
      {"unit_slice", [](FrameTrace& t) { t.need_units[1].slice = 2; }},  // not the summary's
      {"unit_slice", [](FrameTrace& t) { t.need_units.pop_back(); }},    // unit count differs
      {"unit_entries", [](FrameTrace& t) { t.need_units[1].entry_count -= 1; t.need.pop_back(); }},
      {"unit_entries", [](FrameTrace& t) { t.need.push_back(t.need.back()); }},
      {"entry_id", [](FrameTrace& t) { t.need[0].id = 512; }},            // outside the grid
      {"entry_id", [](FrameTrace& t) { t.need[1].id = t.need[0].id; }},   // listed twice
      {"entry_first", [](FrameTrace& t) { t.need[2].first = 1; }},        // below entry 1's 2
      {"entry_first", [](FrameTrace& t) { t.need[5].first = 4; }},        // unit 1 has 4 samples
      {"entry_last", [](FrameTrace& t) { t.need[0].last = 12; }},         // first + last beyond the unit
      {"entry_row_span", [](FrameTrace& t) { t.need[0].row_span = 3; }},  // 3 rows: at most 2
      {"entry_last", [](FrameTrace& t) { t.need[2].last = 1; }},          // last > 0 in one row
      {"entry_last", [](FrameTrace& t) { t.need[0].last = 0; }},          // span 2, last 0
      {"entry_last", [](FrameTrace& t) { t.need[0].last = 1; }},          // 2 rows in 1 sample
  };
  volmem::testing::TempDir tmp;
  for (const Case& c : cases) {
    FrameTrace t = good;
    c.corrupt(t);
    const std::string path = (tmp.path() / "c.vtr").string();
    try {
      TraceWriter w(path, header_for(kDims));
      w.add_frame(t, nullptr);
      FAIL() << c.field << ": corruption accepted";
    } catch (const Error& e) {
      const std::string want = std::string("frame 0: need.") + c.field + ": ";
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << "expected " << want << " in: " << e.what();
      EXPECT_EQ(e.file(), path);
    }
  }
  TraceWriter w((tmp.path() / "ok.vtr").string(), header_for(kDims));
  EXPECT_NO_THROW(w.add_frame(good, nullptr));
}

// The reader checks Need-list ids against the header's renderer.subcube_edge, so the writer requires
// it when a frame carries lists: without it the file would be written and then refused on read.
// A frame the writer refuses for its Need lists leaves nothing of itself in the file: the checks run
// before its first chunk is written, so the caller can add the frame again (here without the lists)
// and finish a trace every reader accepts. Fails if FRAME_INFO goes out before the lists are checked
// (the retried frame's FRAME_INFO would follow a stray one: "frame info out of order").
TEST(NeedLists, ARefusedFrameCanBeAddedAgain) {
  volmem::testing::TempDir tmp;
  const std::string path = (tmp.path() / "retry.vtr").string();
  FrameTrace bad = known_frame();
  compute_need_lists(bad);
  bad.need[0].id = 1u << 30;  // outside the 8^3 grid
  {
    TraceWriter w(path, header_for(kDims));
    EXPECT_THROW(w.add_frame(bad, nullptr), Error);
    w.add_frame(known_frame(), nullptr);  // frame 0 again, without lists
    w.finish();
  }
  TraceReader r(path);
  r.require_intact();
  ASSERT_EQ(r.frame_count(), 1u);
  EXPECT_EQ(r.read_frame(0, StreamSelection{true, false}).touches.size(), known_frame().touches.size());
}

// add_frame_with_need_lists replaces the summaries a frame already carries (a frame read back from a
// trace with cuts, or handed to a second writer) instead of appending to them: the same frame through
// two writers gives two readable files with one cut each.
TEST(NeedLists, TheWriterReplacesTheSummariesAFrameCarries) {
  volmem::testing::TempDir tmp;
  TraceReader r(fly_through_trace(tmp, 2));
  const std::vector<uint32_t> cuts = {4};
  FrameTrace t = r.read_frame(0, StreamSelection{true, true});
  *t.info.add_segment_summaries() = compute_frame_summary(t, 4);  // as a trace recorded with that cut has it
  NeedListsScratch scratch;
  for (const char* name : {"a.vtr", "b.vtr"}) {
    const std::string path = (tmp.path() / name).string();
    pb::TraceHeader h = r.header();
    h.set_frame_count(1);
    {
      TraceWriter w(path, h);
      w.add_frame_with_need_lists(t, nullptr, scratch, cuts);
      w.finish();
    }
    EXPECT_EQ(t.info.segment_summaries_size(), 1) << name;
    TraceReader back(path);
    EXPECT_EQ(back.read_frame_info(0).segment_summaries_size(), 1) << name;
    FrameTrace lists;
    EXPECT_TRUE(back.read_frame_need_lists(0, lists)) << name;
  }
}

TEST(NeedLists, TheWriterRequiresTheHeaderEdgeTheReaderChecksAgainst) {
  FrameTrace t = known_frame();
  compute_need_lists(t);
  pb::TraceHeader no_edge = header_for(kDims);
  no_edge.mutable_renderer()->clear_subcube_edge();
  volmem::testing::TempDir tmp;
  const std::string path = (tmp.path() / "no-edge.vtr").string();
  try {
    TraceWriter w(path, no_edge);
    w.add_frame(t, nullptr);
    w.finish();
    FAIL() << "Need lists written under a header without renderer.subcube_edge";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 0: renderer.subcube_edge: "), std::string::npos) << e.what();
    EXPECT_EQ(e.file(), path);
  }
  EXPECT_FALSE(std::filesystem::exists(path));  // nothing half-written is left behind
  // The same frame without its lists is a valid trace under that header, and reads back.
  FrameTrace plain = known_frame();
  {
    TraceWriter w(path, no_edge);
    w.add_frame(plain, nullptr);
    w.finish();
  }
  TraceReader r(path);
  FrameTrace lists;
  EXPECT_FALSE(r.read_frame_need_lists(0, lists));
  EXPECT_EQ(r.read_frame(0, StreamSelection{true, false}).touches.size(), plain.touches.size());
  // A header whose edge differs from the frame's is refused too, naming both edges.
  pb::TraceHeader other = header_for(kDims);
  other.mutable_renderer()->set_subcube_edge(8);
  try {
    TraceWriter w((tmp.path() / "other-edge.vtr").string(), other);
    w.add_frame(t, nullptr);
    FAIL() << "Need lists written under a header with another sub-cube edge";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("frame 0"), std::string::npos) << what;
    EXPECT_NE(what.find("4"), std::string::npos) << what;
    EXPECT_NE(what.find("8"), std::string::npos) << what;
  }
}

// ---- reader side: files whose Need lists the writer would refuse, crafted with valid checksums ----

uint64_t le_at(const std::string& b, size_t off, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(b[off + size_t(i)])) << (8 * i);
  return v;
}
void put_le_at(std::string& b, size_t off, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) b[off + size_t(i)] = char(uint8_t(v >> (8 * i)));
}
std::string zstd_frame(const std::string& raw) {
  std::string out(ZSTD_compressBound(raw.size()), '\0');
  out.resize(ZSTD_compress(out.data(), out.size(), raw.data(), raw.size(), 3));
  return out;
}
// A zstd skippable frame (RFC 8878 §3.1.2) of `magic` around `content`.
std::string skippable(uint32_t magic, const std::string& content) {
  std::string out(8, '\0');
  put_le_at(out, 0, magic, 4);
  put_le_at(out, 4, content.size(), 4);
  return out + content;
}
// The Need lists' trailer as the writer makes it: the skippable frame around the message's zstd frame.
std::string need_trailer(const std::string& message) {
  return skippable(trace_detail::kNeedSkippableMagic, zstd_frame(message));
}

// Rewrites the file's chunk of `kind` for frame 0 so that its stored payload is its first zstd frame
// followed by `trailer` (FORMAT.md §4-§6: fresh payload and header checksums, later chunks moved, the
// index and the footer rebuilt).
void replace_trailer(const std::string& path, ChunkKind kind, const std::string& trailer) {
  const std::string in = slurp(path);
  const size_t footer = in.size() - kFooterBytes;
  const size_t index_at = size_t(le_at(in, footer, 8));
  std::string out = in.substr(0, kFileHeaderBytes);
  std::vector<std::pair<uint64_t, uint64_t>> placed;  // (offset, stored bytes) per chunk before the index
  bool replaced = false;
  for (size_t pos = kFileHeaderBytes; pos < index_at;) {
    std::string head = in.substr(pos, kChunkHeaderBytes);
    const size_t stored_len = size_t(le_at(head, 16, 8));
    std::string stored = in.substr(pos + kChunkHeaderBytes, stored_len);
    if (uint8_t(head[4]) == uint8_t(kind) && le_at(head, 12, 4) == 0 && !replaced) {
      stored.resize(ZSTD_findFrameCompressedSize(stored.data(), stored.size()));
      stored += trailer;
      replaced = true;
    }
    put_le_at(head, 16, stored.size(), 8);
    put_le_at(head, 32, XXH3_64bits(stored.data(), stored.size()), 8);
    put_le_at(head, 40, XXH3_64bits(head.data(), 40), 8);
    placed.emplace_back(out.size(), stored.size());
    out += head + stored;
    pos += kChunkHeaderBytes + stored_len;
  }
  ASSERT_TRUE(replaced) << "no " << chunk_kind_name(kind) << " chunk for frame 0";
  // the index: its entries follow the moved chunks
  std::string head = in.substr(index_at, kChunkHeaderBytes);
  const std::string stored = in.substr(index_at + kChunkHeaderBytes, size_t(le_at(head, 16, 8)));
  std::string raw(size_t(le_at(head, 24, 8)), '\0');
  ASSERT_EQ(ZSTD_decompress(raw.data(), raw.size(), stored.data(), stored.size()), raw.size());
  pb::TraceIndex index;
  ASSERT_TRUE(index.ParseFromString(raw));
  ASSERT_EQ(size_t(index.chunks_size()), placed.size());
  for (size_t i = 0; i < placed.size(); ++i) {
    index.mutable_chunks(int(i))->set_offset(placed[i].first);
    index.mutable_chunks(int(i))->set_stored_bytes(placed[i].second);
  }
  raw = index.SerializeAsString();
  const std::string index_stored = zstd_frame(raw);
  put_le_at(head, 16, index_stored.size(), 8);
  put_le_at(head, 24, raw.size(), 8);
  put_le_at(head, 32, XXH3_64bits(index_stored.data(), index_stored.size()), 8);
  put_le_at(head, 40, XXH3_64bits(head.data(), 40), 8);
  const uint64_t new_index_at = out.size();
  out += head + index_stored;
  std::string foot = in.substr(footer);
  put_le_at(foot, 0, new_index_at, 8);
  put_le_at(foot, 8, kChunkHeaderBytes + index_stored.size(), 8);
  put_le_at(foot, 16, XXH3_64bits(foot.data(), 16), 8);
  out += foot;
  std::filesystem::remove(path);
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(out.data(), std::streamsize(out.size()));
}

// The known frame's trace (with its summary unless `summary` is false) with its Need lists replaced by
// `trailer`; returns the path.
std::string crafted_trace(const volmem::testing::TempDir& tmp, const std::string& trailer, bool summary = true) {
  const std::string path = (tmp.path() / "crafted.vtr").string();
  FrameTrace t = known_frame();
  if (!summary) t.info.clear_summary();
  compute_need_lists(t);
  {
    TraceWriter w(path, header_for(kDims));
    w.add_frame(t, nullptr);
    w.finish();
  }
  replace_trailer(path, ChunkKind::kSubcube, trailer);
  return path;
}

// Reading the lists fails with `want` in the message, naming the file; returns the frame as left.
FrameTrace expect_need_error(const std::string& path, const std::string& want) {
  FrameTrace lists;
  try {
    TraceReader r(path);
    r.read_frame_need_lists(0, lists);
    ADD_FAILURE() << "accepted; expected " << want;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << "expected " << want << " in: " << e.what();
    EXPECT_EQ(e.file(), path);
  }
  return lists;
}

std::string encoded_lists(const FrameTrace& t) {
  std::string m;
  trace_detail::encode_need_lists(t, m);
  return m;
}

TEST(NeedListsReader, AnUnchangedCraftedTrailerReads) {
  volmem::testing::TempDir tmp;
  FrameTrace t = known_frame();
  compute_need_lists(t);
  const std::string path = crafted_trace(tmp, need_trailer(encoded_lists(t)));
  TraceReader r(path);
  FrameTrace lists;
  ASSERT_TRUE(r.read_frame_need_lists(0, lists));
  EXPECT_EQ(lists.need.size(), t.need.size());
  EXPECT_NO_THROW(r.read_frame(0, StreamSelection{true, true}));
}

// Every check of validate_need_lists, on the reader's side: the writer's cases of
// EveryCorruptionIsAClearError, stored anyway.
TEST(NeedListsReader, EveryEntryCorruptionIsAClearError) {
  FrameTrace good = known_frame();
  compute_need_lists(good);
  struct Case {
    const char* field;
    std::function<void(FrameTrace&)> corrupt;
  };
  const Case cases[] = {
      {"unit_slice", [](FrameTrace& t) { t.need_units[1].slice = 0; }},  // encodes as slice 0 twice
      {"unit_slice", [](FrameTrace& t) { t.need_units[1].slice = 2; }},
      {"unit_slice", [](FrameTrace& t) { t.need_units.pop_back(), t.need.resize(4); }},
      {"unit_entries", [](FrameTrace& t) { t.need_units[1].entry_count -= 1; t.need.pop_back(); }},
      {"unit_entries", [](FrameTrace& t) {  // the same total, unit 0's last entry moved into unit 1
         t.need_units[0].entry_count -= 1, t.need_units[1].entry_begin -= 1, t.need_units[1].entry_count += 1;
         t.need[3].first = 0;
       }},
      {"entry_id", [](FrameTrace& t) { t.need[0].id = 512; }},
      {"entry_id", [](FrameTrace& t) { t.need[1].id = t.need[0].id; }},
      {"entry_first", [](FrameTrace& t) { t.need[5].first = 4; }},
      {"entry_last", [](FrameTrace& t) { t.need[0].last = 12; }},
      {"entry_row_span", [](FrameTrace& t) { t.need[0].row_span = 3; }},
      {"entry_last", [](FrameTrace& t) { t.need[2].last = 1; }},
      {"entry_last", [](FrameTrace& t) { t.need[0].last = 0; }},
      {"entry_last", [](FrameTrace& t) { t.need[0].last = 1; }},
  };
  volmem::testing::TempDir tmp;
  for (const Case& c : cases) {
    FrameTrace t = good;
    c.corrupt(t);
    SCOPED_TRACE(c.field);
    expect_need_error(crafted_trace(tmp, need_trailer(encoded_lists(t))), std::string("frame 0: need.") + c.field + ": ");
  }
}

// FORMAT.md §10: column lengths are checked against FRAME_INFO before anything is sized from them. A
// payload of zeros decompresses to millions of entries from a few hundred stored bytes; the reader
// must refuse it without allocating them (the frame object it filled keeps no capacity).
TEST(NeedListsReader, HostileCountsAreRefusedBeforeAllocation) {
  volmem::testing::TempDir tmp;
  auto message = [](uint64_t units, uint64_t entries) {
    std::string m;
    trace_detail::wire::Encoder e(m);
    e.scalar(1, 0);  // frame 0
    for (int field = 3; field <= 8; ++field) {  // zeros, but unit 0's entry count: the counts add up
      e.column(field, [&](trace_detail::wire::VarintWriter& c) {
        if (field == 4) c.put(entries);
        const uint64_t zeros = field <= 4 ? units - (field == 4) : entries;
        for (uint64_t i = 0; i < zeros; ++i) c.put(0);
      });
    }
    return m;
  };
  const uint64_t kMany = uint64_t(1) << 22;
  {  // summary: 2 units, 6 entries
    const FrameTrace left = expect_need_error(crafted_trace(tmp, need_trailer(message(2, kMany))),
                                              "frame 0: need.unit_entries: 4194304 entries, the FRAME_INFO summary's "
                                              "unit_need sums to 6");
    EXPECT_EQ(left.need.capacity(), 0u);
    const FrameTrace units = expect_need_error(crafted_trace(tmp, need_trailer(message(kMany, 6))),
                                               "frame 0: need.unit_slice: 4194304 work units, the FRAME_INFO summary has 2");
    EXPECT_EQ(units.need_units.capacity(), 0u);
  }
  {  // no summary: the frame's 4 rows and its touches bound them
    const FrameTrace left = expect_need_error(crafted_trace(tmp, need_trailer(message(2, kMany)), false),
                                              "frame 0: need.unit_entries: 4194304 entries, the frame has ");
    EXPECT_EQ(left.need.capacity(), 0u);
    const FrameTrace units = expect_need_error(crafted_trace(tmp, need_trailer(message(kMany, 6)), false),
                                               "frame 0: need.unit_slice: 4194304 work units, the frame has 4 rows");
    EXPECT_EQ(units.need_units.capacity(), 0u);
  }
}

// Wire-level problems of the message and of the frames around it: chunk-level errors.
TEST(NeedListsReader, MalformedTrailersAreClearErrors) {
  volmem::testing::TempDir tmp;
  FrameTrace t = known_frame();
  compute_need_lists(t);
  const std::string good = encoded_lists(t);
  const std::string place = "chunk 2 (frame 0): Need lists: ";
  // the frame number is 64 bits on the wire's varint: 2^32 must not read as frame 0
  {
    std::string m;
    trace_detail::wire::put_varint(m, 1 << 3);
    trace_detail::wire::put_varint(m, uint64_t(1) << 32);
    expect_need_error(crafted_trace(tmp, need_trailer(m + good.substr(2))), "chunk 2 (frame 0): Need lists name frame 4294967296");
  }
  // a second frame inside the Need lists' skippable frame: a skippable one would be skipped silently
  expect_need_error(crafted_trace(tmp, skippable(trace_detail::kNeedSkippableMagic,
                                                 zstd_frame(good) + skippable(0x184D2A50, "junk"))),
                    place + "the skippable frame holds more than one zstd frame");
  expect_need_error(crafted_trace(tmp, skippable(trace_detail::kNeedSkippableMagic, zstd_frame(good) + zstd_frame(good))),
                    place + "the skippable frame holds more than one zstd frame");
  // a second skippable frame behind the Need lists' one, on either read path
  {
    const std::string path = crafted_trace(tmp, need_trailer(good) + skippable(0x184D2A50, "junk"));
    expect_need_error(path, place + "the data after the stream's zstd frame is not one Need-lists skippable frame");
    TraceReader r(path);
    EXPECT_THROW(r.read_frame(0, StreamSelection{true, false}), Error);
  }
  expect_need_error(crafted_trace(tmp, skippable(0x184D2A50, zstd_frame(good))),
                    place + "the data after the stream's zstd frame is not one Need-lists skippable frame");
  expect_need_error(crafted_trace(tmp, std::string(need_trailer(good)).substr(0, 20)),
                    place + "the data after the stream's zstd frame is not one Need-lists skippable frame");
  expect_need_error(crafted_trace(tmp, skippable(trace_detail::kNeedSkippableMagic, "not a zstd frame")),
                    place + "zstd frame without a valid content size");
  expect_need_error(crafted_trace(tmp, need_trailer(std::string("\x07\x01", 2))), place + "malformed field tag");
  {
    std::string m = good;
    trace_detail::wire::put_varint(m, 2 << 3);  // segment_rows 128
    trace_detail::wire::put_varint(m, 128);
    expect_need_error(crafted_trace(tmp, need_trailer(m)), place + "segment_rows is not 0");
  }
  {
    std::string m = good;
    trace_detail::wire::put_varint(m, 8 << 3 | 0);  // entry_last: one more value, unpacked
    trace_detail::wire::put_varint(m, 0);
    expect_need_error(crafted_trace(tmp, need_trailer(m)), place + "entry columns have different lengths");
  }
  {
    std::string m = good;
    trace_detail::wire::put_varint(m, 3 << 3 | 0);  // one more unit_slice value, unpacked
    trace_detail::wire::put_varint(m, 1);
    expect_need_error(crafted_trace(tmp, need_trailer(m)), place + "unit columns have different lengths");
  }
  {
    pb::NeedLists lists;
    ASSERT_TRUE(lists.ParseFromString(good));
    lists.set_entry_first(1, ~uint64_t{0});  // the second entry's delta: first overflows 64 bits
    expect_need_error(crafted_trace(tmp, need_trailer(lists.SerializeAsString())), place + "entry_first overflows");
  }
  {
    // an entry id beyond 32 bits (NeedEntry holds 32, as SubcubeTouch): refused, not truncated
    pb::NeedLists lists;
    ASSERT_TRUE(lists.ParseFromString(good));
    lists.set_entry_id(0, int64_t{1} << 32);  // the first entry's delta from 0: its id
    expect_need_error(crafted_trace(tmp, need_trailer(lists.SerializeAsString())), place + "entry_id beyond 32 bits");
  }
  {
    // entry_row_span beyond 32 bits (trace.proto declares it uint32; the wire carries any varint)
    pb::NeedLists lists;
    ASSERT_TRUE(lists.ParseFromString(good));
    lists.clear_entry_row_span();
    std::string m = lists.SerializeAsString(), col;
    for (int k = 0; k < lists.entry_id_size(); ++k) trace_detail::wire::put_varint(col, k == 0 ? uint64_t(1) << 32 : 0);
    trace_detail::wire::put_varint(m, 7 << 3 | 2);
    trace_detail::wire::put_varint(m, col.size());
    m += col;
    expect_need_error(crafted_trace(tmp, need_trailer(m)), place + "entry_row_span out of range");
  }
  {
    pb::NeedLists lists;
    ASSERT_TRUE(lists.ParseFromString(good));
    lists.set_unit_entries(0, 7);  // more than the 6 stored
    expect_need_error(crafted_trace(tmp, need_trailer(lists.SerializeAsString())), place + "unit entry counts out of range");
    lists.set_unit_entries(0, 1);  // 1 + 2 of 6
    expect_need_error(crafted_trace(tmp, need_trailer(lists.SerializeAsString())),
                      place + "unit entry counts do not sum to the stored entries");
  }
  // a skippable frame behind any other chunk's payload is refused too (FORMAT.md §4: one zstd frame)
  {
    const std::string path = (tmp.path() / "info.vtr").string();
    {
      TraceWriter w(path, header_for(kDims));
      w.add_frame(t, nullptr);
      w.finish();
    }
    replace_trailer(path, ChunkKind::kFrameInfo, skippable(0x184D2A50, "junk"));
    try {
      TraceReader r(path);
      (void)r.read_frame(0, StreamSelection{true, true});
      ADD_FAILURE() << "a skippable frame behind FRAME_INFO accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("data after the payload's zstd frame"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace volmem
