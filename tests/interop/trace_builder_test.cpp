// FrameBuilder (formats/trace_builder.h): a plain sample list becomes a frame that decodes to exactly
// the same positions, whose sub-cube stream equals the brute-force first-touch list, and that the
// container writes and reads back with consistent counts and hashes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "status.h"
#include "trace_builder.h"
#include "trace_io.h"

namespace volmem {
namespace {

struct Sample {
  uint32_t slice, v;
  int64_t column;
  int64_t p[3];
};

const uint32_t kDims[3] = {40, 36, 32};

std::vector<Sample> decode(const FrameTrace& t) {
  std::vector<Sample> out;
  for (const RowRecord& r : t.rows)
    for_each_sample(t, r, [&](uint32_t c, int64_t x, int64_t y, int64_t z) { out.push_back({r.slice, r.v, c, {x, y, z}}); });
  return out;
}

// Brute force: per row, every sub-cube of every sample's 2x2x2 neighbourhood at its first sample.
std::vector<std::pair<uint64_t, uint32_t>> brute_touches(const FrameTrace& t, const RowRecord& r, uint32_t n) {
  const uint64_t gx = (kDims[0] + n - 1) / n, gy = (kDims[1] + n - 1) / n;
  std::vector<std::pair<uint64_t, uint32_t>> out;
  std::set<uint64_t> seen;
  uint32_t ordinal = 0;
  for_each_sample(t, r, [&](uint32_t, int64_t x, int64_t y, int64_t z) {
    std::set<uint64_t> ids;  // ascending id within one sample
    for (int k = 0; k < 8; ++k) {
      const int64_t vx = (x >> kFracBits) + (k & 1), vy = (y >> kFracBits) + ((k >> 1) & 1),
                    vz = (z >> kFracBits) + ((k >> 2) & 1);
      ids.insert(uint64_t(vx / n) + gx * (uint64_t(vy / n) + gy * uint64_t(vz / n)));
    }
    for (uint64_t id : ids)
      if (seen.insert(id).second) out.push_back({id, ordinal});
    ++ordinal;
  });
  return out;
}

void expect_touches_match_brute_force(const FrameTrace& t, uint32_t n) {
  for (const RowRecord& r : t.rows) {
    const auto want = brute_touches(t, r, n);
    ASSERT_EQ(want.size(), r.touch_count) << "row slice " << r.slice << " v " << r.v;
    for (uint32_t k = 0; k < r.touch_count; ++k) {
      EXPECT_EQ(t.touches[r.touch_begin + k].id, want[k].first);
      EXPECT_EQ(t.touches[r.touch_begin + k].ordinal, want[k].second);
    }
  }
}

std::string temp_path(const char* name) {
  return (testing::TempDir() + "/" + name + "." + std::to_string(::getpid()));
}

pb::TraceHeader header_for(uint32_t n, uint32_t frames) {
  pb::TraceHeader h;
  h.mutable_volume()->set_dim_x(kDims[0]);
  h.mutable_volume()->set_dim_y(kDims[1]);
  h.mutable_volume()->set_dim_z(kDims[2]);
  h.mutable_renderer()->set_subcube_edge(n);
  h.set_frame_count(frames);
  h.add_levels("subcube");
  h.add_levels("voxel");
  return h;
}

// A DDA-like frame: per slice a plane, per scanline a progression, with holes and a one-sample row.
std::vector<Sample> dda_samples(bool with_columns) {
  std::vector<Sample> s;
  for (uint32_t slice = 0; slice < 4; ++slice)
    for (uint32_t v = 0; v < 6; ++v) {
      const int64_t p0[3] = {kFixedOne * 2 + 9000 * v + 333 * slice, kFixedOne * 3 + 70000 * v, kFixedOne * (4 + 6 * slice) + 5 * v};
      const int64_t step[3] = {60001, 1234, -77};
      std::vector<int64_t> cols;
      if (v == 2) cols = {0, 1, 2, 7, 8, 20, 21, 22};      // early-termination holes
      else if (v == 4) cols = {13};                          // a single sample
      else for (int64_t c = 0; c < 30; ++c) cols.push_back(c);
      for (int64_t c : cols)
        s.push_back({slice, v, with_columns ? c : kUnknownColumn, {p0[0] + c * step[0], p0[1] + c * step[1], p0[2] + c * step[2]}});
    }
  return s;
}

FrameTrace build(const std::vector<Sample>& samples, uint32_t n, uint32_t frame = 0) {
  FrameBuilder b(frame, kDims, n);
  for (const Sample& s : samples) b.add_sample(s.slice, s.v, s.column, s.p[0], s.p[1], s.p[2]);
  return b.finish();
}

void expect_same_positions(const std::vector<Sample>& want, const FrameTrace& t) {
  const std::vector<Sample> got = decode(t);
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].slice, want[i].slice) << i;
    EXPECT_EQ(got[i].v, want[i].v) << i;
    for (int a = 0; a < 3; ++a) ASSERT_EQ(got[i].p[a], want[i].p[a]) << "sample " << i << " axis " << a;
  }
}

TEST(TraceBuilder, ProgressionRowsWithColumnsAreOneRecordPerScanline) {
  const auto samples = dda_samples(true);
  FrameTrace t = build(samples, 4);
  EXPECT_EQ(t.rows.size(), 24u);  // 4 slices x 6 scanlines, none split
  expect_same_positions(samples, t);
  // the hole row keeps its real columns and the DDA step
  const RowRecord& holes = t.rows[2];
  ASSERT_EQ(holes.run_count, 3u);
  EXPECT_EQ(t.runs[holes.run_begin + 1].begin, 7u);
  EXPECT_EQ(t.runs[holes.run_begin + 2].length, 3u);
  EXPECT_EQ(holes.step[0], 60001);
  // the single-sample row inherits its slice's step, so p0 is what the DDA would have recorded
  const RowRecord& single = t.rows[4];
  EXPECT_EQ(single.step[0], 60001);
  EXPECT_EQ(single.p0[0], kFixedOne * 2 + 9000 * 4);
  EXPECT_EQ(t.info.sample_count(), samples.size());
  EXPECT_EQ(t.info.voxel_hash(), hash_voxel_stream(t));
  EXPECT_EQ(t.info.subcube_hash(), hash_subcube_stream(t));
}

TEST(TraceBuilder, UnknownColumnsStillGiveExactRowsAndFindHoles) {
  const auto samples = dda_samples(false);
  FrameTrace t = build(samples, 4);
  EXPECT_EQ(t.rows.size(), 24u);
  expect_same_positions(samples, t);
  const RowRecord& holes = t.rows[2];
  EXPECT_EQ(holes.run_count, 3u) << "holes must be found from the position gaps";
  EXPECT_EQ(holes.step[1], 1234);
}

TEST(TraceBuilder, ArbitraryPositionsSplitIntoExactRecords) {
  std::mt19937_64 rng(7);
  std::vector<Sample> samples;
  for (uint32_t v = 0; v < 5; ++v)
    for (int i = 0; i < 17; ++i) {
      Sample s{1, v, kUnknownColumn, {}};
      for (int a = 0; a < 3; ++a) s.p[a] = int64_t(rng() % uint64_t((kDims[a] - 1) * kFixedOne));
      samples.push_back(s);
    }
  FrameBuilder b(0, kDims, 2);
  for (const Sample& s : samples) b.add_sample(s.slice, s.v, s.column, s.p[0], s.p[1], s.p[2]);
  FrameTrace t = b.finish();
  EXPECT_GT(t.rows.size(), 5u);
  EXPECT_EQ(b.stats().split_scanlines, 5u);
  expect_same_positions(samples, t);
  expect_touches_match_brute_force(t, 2);
}

TEST(TraceBuilder, SubcubeFirstTouchesMatchBruteForceForSeveralEdges) {
  for (uint32_t n : {2u, 4u, 8u}) {
    FrameTrace t = build(dda_samples(true), n);
    expect_touches_match_brute_force(t, n);
    EXPECT_EQ(t.info.subcube_touch_count(), t.touches.size());
  }
}

TEST(TraceBuilder, WrittenFramesReadBackIdentically) {
  const std::string path = temp_path("builder.trace");
  const auto samples = dda_samples(true);
  {
    TraceWriter w(path, header_for(4, 2));
    w.add_frame(build(samples, 4, 0), nullptr);
    w.add_frame(build(samples, 4, 1), nullptr);
    w.finish();
  }
  TraceReader r(path);
  ASSERT_EQ(r.frame_count(), 2u);
  const FrameTrace t = r.read_frame(1, StreamSelection{});  // validates counts, ranges and both hashes
  expect_same_positions(samples, t);
  const FrameTrace fresh = build(samples, 4, 1);
  EXPECT_EQ(t.info.voxel_hash(), fresh.info.voxel_hash());
  EXPECT_EQ(t.info.subcube_hash(), fresh.info.subcube_hash());
  std::remove(path.c_str());
}

// Huge columns and steps: p0 = p - c*step would overflow int64, so the builder must fall back to rows
// whose decode arithmetic stays in range (and still decode exactly).
TEST(TraceBuilder, HugeColumnsNeverOverflowTheRowOrigin) {
  const uint32_t wide[3] = {uint32_t{1} << 31, 8, 8};
  FrameBuilder b(0, wide, 4);
  const int64_t c0 = 4000000000, x0 = int64_t{1} << 46, step = int64_t{1} << 40;
  for (int64_t i = 0; i < 3; ++i) b.add_sample(0, 0, c0 + i, x0 + i * step, kFixedOne, kFixedOne);
  const FrameTrace t = b.finish();
  std::vector<int64_t> xs;
  for (const RowRecord& r : t.rows) {
    EXPECT_LT(r.p0[0], int64_t{1} << 62);
    EXPECT_GT(r.p0[0], -(int64_t{1} << 62));
    for_each_sample(t, r, [&](uint32_t c, int64_t x, int64_t, int64_t) {
      EXPECT_GE(int64_t(c), c0);
      xs.push_back(x);
    });
  }
  EXPECT_EQ(xs, (std::vector<int64_t>{x0, x0 + step, x0 + 2 * step}));
  FrameBuilder c(0, wide, 4);
  EXPECT_THROW(c.add_sample(0, 0, int64_t{1} << 33, 0, 0, 0), Error) << "columns are 32-bit";
}

TEST(TraceBuilder, RejectsSamplesOutsideTheVolumeAndOutOfOrder) {
  FrameBuilder b(0, kDims, 4);
  b.add_sample(0, 0, kUnknownColumn, 0, 0, 0);
  try {
    b.add_sample(0, 0, kUnknownColumn, int64_t(kDims[0] - 1) * kFixedOne, 0, 0);  // neighbourhood leaves x
    FAIL() << "accepted a sample at x = dim-1";
  } catch (const Error& e) {
    EXPECT_EQ(e.place(), "sample 1");
    EXPECT_NE(e.problem().find("outside"), std::string::npos);
  }
  EXPECT_THROW(b.add_sample(0, 0, kUnknownColumn, -1, 0, 0), Error);
  b.add_sample(2, 3, kUnknownColumn, 0, 0, 0);
  EXPECT_THROW(b.add_sample(1, 0, kUnknownColumn, 0, 0, 0), Error) << "slice went back";
  EXPECT_THROW(b.add_sample(2, 1, kUnknownColumn, 0, 0, 0), Error) << "scanline went back";
  FrameBuilder c(0, kDims, 4);
  c.add_sample(0, 0, 5, 0, 0, 0);
  EXPECT_THROW(c.add_sample(0, 0, 5, 0, 0, 0), Error) << "column did not increase";
  EXPECT_THROW(c.add_sample(0, 0, kUnknownColumn, 0, 0, 0), Error) << "mixed known/unknown columns";
  EXPECT_THROW(FrameBuilder(0, kDims, 3), Error) << "odd sub-cube edge";
}

}  // namespace
}  // namespace volmem
