// The recorded streams: sub-cube stream against brute force from the voxel stream, every sample inside
// the volume and the frustum, re-rendering from the trace alone is bit-identical (what replay relies on),
// thread-count independence, and the options (early termination, space leaping, shadows) changing the
// accesses exactly as they change the image.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "image.h"
#include "render_core.h"
#include "status.h"
#include "test_util.h"
#include "trace_io.h"

namespace {

using namespace tgtest;
using volmem::FrameTrace;
using volmem::RowRecord;
using volmem::SubcubeTouch;

// Per row: the sub-cubes the samples' 2x2x2 neighbourhoods reach, in first-touch order (corners in order
// dx | dy<<1 | dz<<2 within a sample), computed the slow obvious way.
void expect_subcubes_match_brute_force(const FrameTrace& t, const uint32_t dims[3], uint32_t n) {
  const uint64_t gx = (dims[0] + n - 1) / n, gy = (dims[1] + n - 1) / n;
  uint64_t total = 0;
  for (const RowRecord& r : t.rows) {
    std::set<uint64_t> seen;
    std::vector<SubcubeTouch> expect;
    uint32_t ordinal = 0;
    volmem::for_each_sample(t, r, [&](uint32_t, int64_t x, int64_t y, int64_t z) {
      for (int i = 0; i < 8; ++i) {
        const uint64_t vx = uint64_t(x >> 16) + (i & 1), vy = uint64_t(y >> 16) + ((i >> 1) & 1),
                       vz = uint64_t(z >> 16) + ((i >> 2) & 1);
        const uint64_t id = vx / n + gx * (vy / n + gy * (vz / n));
        if (seen.insert(id).second) expect.push_back({id, ordinal});
      }
      ++ordinal;
    });
    ASSERT_EQ(ordinal, r.sample_count);
    ASSERT_EQ(expect.size(), r.touch_count) << "slice " << r.slice << " row " << r.v;
    for (size_t k = 0; k < expect.size(); ++k) {
      ASSERT_EQ(t.touches[r.touch_begin + k].id, expect[k].id) << "slice " << r.slice << " row " << r.v << " touch " << k;
      ASSERT_EQ(t.touches[r.touch_begin + k].ordinal, expect[k].ordinal);
    }
    total += expect.size();
  }
  EXPECT_EQ(total, t.info.subcube_touch_count());
}

// Every sample lies inside the volume (0 <= p < dim-1), on its slice plane, in front of the near plane
// and inside the view frustum; rows are in render order and counts add up.
void expect_samples_inside(const vt::RenderedFrame& rf, double near_world) {
  const vt::FrameGeometry& g = rf.geometry;
  const FrameTrace& t = rf.trace;
  uint64_t samples = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (i > 0) {
      const RowRecord& p = t.rows[i - 1];
      ASSERT_TRUE(p.slice < r.slice || (p.slice == r.slice && p.v < r.v)) << "rows out of render order";
    }
    ASSERT_EQ(r.sample_begin, samples);
    samples += r.sample_count;
    const double d = g.first_depth + r.slice * g.spacing;
    volmem::for_each_sample(t, r, [&](uint32_t c, int64_t x, int64_t y, int64_t z) {
      const int64_t p[3] = {x, y, z};
      double rel[3];
      for (int a = 0; a < 3; ++a) {
        ASSERT_GE(p[a], 0);
        ASSERT_LT(p[a], (int64_t(g.dims[a]) - 1) << 16);
        rel[a] = double(p[a]) / 65536.0 * g.rel[a] - g.eye[a];
      }
      const double depth = rel[0] * g.dir[0] + rel[1] * g.dir[1] + rel[2] * g.dir[2];
      ASSERT_NEAR(depth, d, 1e-3) << "sample off its slice plane";
      ASSERT_GE(depth, near_world - 1e-3);
      const double pu = rel[0] * g.u[0] + rel[1] * g.u[1] + rel[2] * g.u[2];
      const double pv = rel[0] * g.v[0] + rel[1] * g.v[1] + rel[2] * g.v[2];
      const double hx = g.perspective ? depth * g.tan_x : g.half_w, hy = g.perspective ? depth * g.tan_y : g.half_h;
      ASSERT_LE(std::fabs(pu), hx * (1 + 1e-6) + 1e-3) << "outside the frustum";
      ASSERT_LE(std::fabs(pv), hy * (1 + 1e-6) + 1e-3) << "outside the frustum";
      // and at its own grid column
      const double col = g.perspective ? (pu / depth / g.tan_x + 1) * g.grid_w / 2 - 0.5 : (pu / g.half_w + 1) * g.grid_w / 2 - 0.5;
      // fixed point: p0 and step are each within 2^-17 voxel per axis, so column c is within
      // (1 + c) * 2^-17 * sqrt(3) voxel of its exact position; in grid columns at this depth:
      const double pixel = g.perspective ? depth * 2 * g.tan_x / g.grid_w : 2 * g.half_w / g.grid_w;
      ASSERT_NEAR(col, double(c), 1e-6 + (1.0 + c) * std::ldexp(1.0, -17) * std::sqrt(3.0) * std::max({g.rel[0], g.rel[1], g.rel[2]}) / pixel);
    });
  }
  EXPECT_EQ(samples, t.info.sample_count());
}

// Replay's path: re-render the frame from the trace alone (header, geometry, rows, and per sample the 8
// voxels fetched from a plain copy of the volume) through render_core. Must be bit-identical.
volmem::Image rerender_from_trace(const Scene& sc, const FrameTrace& t) {
  const std::vector<uint16_t> vol = volmem::materialise(*sc.source);
  const uint32_t dx = sc.source->info().dims[0], dy = sc.source->info().dims[1];
  const volmem::render::RenderSetup setup = volmem::render::RenderSetup::from_trace(sc.header, t.info.geometry());
  volmem::render::Compositor comp(setup);
  for (const RowRecord& r : t.rows) {
    comp.begin_row(r.slice, r.v);
    volmem::for_each_sample(t, r, [&](uint32_t c, int64_t x, int64_t y, int64_t z) {
      uint16_t vox[8];
      for (int i = 0; i < 8; ++i) {
        const size_t vx = size_t(x >> 16) + (i & 1), vy = size_t(y >> 16) + ((i >> 1) & 1), vz = size_t(z >> 16) + ((i >> 2) & 1);
        vox[i] = vol[(vz * dy + vy) * dx + vx];
      }
      comp.add_sample(vox, x, y, z, c);
    });
  }
  return comp.finish();
}

struct Case {
  const char* volume;
  const char* path;
  uint32_t w, h, frame, n;
};

class StreamCases : public ::testing::TestWithParam<Case> {};

TEST_P(StreamCases, SubcubesSamplesAndRerender) {
  const Case& c = GetParam();
  vt::RecordRequest r = request(c.volume, c.path, c.w, c.h);
  r.subcube_edge = c.n;
  Scene sc(r);
  const vt::RenderedFrame rf = sc.render(c.frame, 2);
  ASSERT_GT(rf.trace.info.sample_count(), 0u);
  expect_subcubes_match_brute_force(rf.trace, rf.geometry.dims, c.n);
  const double scale = (std::max({rf.geometry.dims[0], rf.geometry.dims[1], rf.geometry.dims[2]}) - 1) / 2.0;
  expect_samples_inside(rf, sc.cameras[c.frame].near() * scale);
  const volmem::Image again = rerender_from_trace(sc, rf.trace);
  EXPECT_EQ(again.rgba, rf.image.rgba) << "the image does not follow from the trace alone";
}

INSTANTIATE_TEST_SUITE_P(
    Paths, StreamCases,
    ::testing::Values(Case{"marschner-lobb:size=24", "orbit:frames=3,elevation=25", 32, 32, 1, 4},
                      Case{"spheres:size=30", "orbit:frames=5,elevation=-15,parallel=1", 28, 24, 2, 6},
                      Case{"shepp-logan:size=28", "walkthrough", 32, 32, 12, 4},
                      Case{"shepp-logan:dims=30x22x26", "flythrough", 30, 30, 7, 2},
                      // a z step of the sub-cube id of 256*256 = 2^16: beyond the 16-bit steps the row chunks
                      // pack their touches in (renderer.cpp PackedTouches), so every such touch is escaped
                      Case{"marschner-lobb:dims=512x512x4", "orbit:frames=2,elevation=60", 24, 24, 1, 2}));

TEST(Streams, ByteIdenticalTraceForAnyThreadCount) {
  const auto dir = temp_dir("threads");
  std::string first;
  for (uint32_t threads : {1u, 2u, 3u}) {
    vt::RecordRequest r = request("marschner-lobb:size=24", "orbit:frames=2", 40, 40);
    r.threads = threads;
    r.early_termination = true;
    r.termination_alpha = 0.9;
    r.out = (dir / ("t" + std::to_string(threads) + ".trace")).string();
    vt::run_recording(r);
    const std::string bytes = read_bytes(r.out);
    ASSERT_GT(bytes.size(), 1000u);
    if (first.empty()) first = bytes;
    else EXPECT_EQ(bytes, first) << threads << " threads";
  }
  std::filesystem::remove_all(dir);
}

// Two frames' streams and images are the same, field by field.
void expect_same_frame(const vt::RenderedFrame& a, const vt::RenderedFrame& b, const std::string& what) {
  ASSERT_EQ(a.trace.rows.size(), b.trace.rows.size()) << what;
  for (size_t i = 0; i < a.trace.rows.size(); ++i) {
    const RowRecord &x = a.trace.rows[i], &y = b.trace.rows[i];
    ASSERT_TRUE(x.slice == y.slice && x.v == y.v && x.sample_count == y.sample_count &&
                x.sample_begin == y.sample_begin && x.touch_begin == y.touch_begin &&
                x.touch_count == y.touch_count && x.run_begin == y.run_begin && x.run_count == y.run_count)
        << what << ": row " << i;
  }
  ASSERT_EQ(a.trace.touches.size(), b.trace.touches.size()) << what;
  for (size_t k = 0; k < a.trace.touches.size(); ++k)
    ASSERT_TRUE(a.trace.touches[k].id == b.trace.touches[k].id && a.trace.touches[k].ordinal == b.trace.touches[k].ordinal)
        << what << ": touch " << k;
  ASSERT_EQ(a.trace.runs.size(), b.trace.runs.size()) << what;
  for (size_t k = 0; k < a.trace.runs.size(); ++k)
    ASSERT_TRUE(a.trace.runs[k].begin == b.trace.runs[k].begin && a.trace.runs[k].length == b.trace.runs[k].length)
        << what << ": run " << k;
  EXPECT_EQ(a.trace.info.sample_count(), b.trace.info.sample_count()) << what;
  EXPECT_EQ(a.image.rgba, b.image.rgba) << what;
}

// The renderer reuses its buffers across frames (the row chunks', and a recycled frame's vectors, handed
// back the way the recorder does it: before the next frame's merge). Frames rendered one after another
// by one renderer, in an order where the streams grow and shrink, equal each frame rendered by a fresh
// renderer: nothing of an earlier frame survives in a later one.
TEST(Streams, ReusedBuffersLeaveNoTraceOfEarlierFrames) {
  vt::RecordRequest r = request("marschner-lobb:size=24", "orbit:frames=4,elevation=35", 40, 36);
  r.early_termination = true;  // rows of different lengths and runs from frame to frame
  r.termination_alpha = 0.9;
  const Scene reused(r);
  std::vector<uint32_t> order = {2, 0, 3, 1, 1};
  vt::RenderedFrame previous;
  bool have_previous = false;
  for (uint32_t threads : {1u, 2u})
    for (uint32_t f : order) {
      vt::RenderOptions o;
      o.threads = threads;
      o.before_merge = [&] {
        if (have_previous) reused.renderer->recycle(std::move(previous));
      };
      vt::RenderedFrame rf = reused.renderer->render(f, reused.cameras[f], o);
      const Scene fresh(r);
      expect_same_frame(fresh.render(f, 1), rf, "frame " + std::to_string(f) + ", " + std::to_string(threads) + " threads");
      previous = std::move(rf);
      have_previous = true;
    }
}

TEST(Streams, RecordedTraceReadsBackWithMatchingHashes) {
  const auto dir = temp_dir("readback");
  vt::RecordRequest r = request("spheres:size=24", "orbit:frames=2", 32, 32);
  r.out = (dir / "s.trace").string();
  vt::run_recording(r);
  volmem::TraceReader reader(r.out);
  ASSERT_EQ(reader.frame_count(), 2u);
  Scene sc(r);
  for (uint32_t f = 0; f < 2; ++f) {
    const FrameTrace t = reader.read_frame(f, {});
    vt::RenderedFrame rf = sc.render(f);
    EXPECT_EQ(t.rows.size(), rf.trace.rows.size());
    EXPECT_EQ(t.info.voxel_hash(), volmem::hash_voxel_stream(rf.trace));
    EXPECT_EQ(t.info.subcube_hash(), volmem::hash_subcube_stream(rf.trace));
    EXPECT_EQ(reader.read_image(f).rgba, rf.image.rgba);
  }
  std::filesystem::remove_all(dir);
}

// A sub-cube grid beyond 2^32 cells (the 32-bit ids of SubcubeTouch) is refused with a clear error
// before anything is rendered (procedural: no voxel is evaluated; the brick table takes ~270 MB).
TEST(Streams, ASubcubeGridBeyond32BitIdsIsRefused) {
  const auto dir = temp_dir("grid");
  vt::RecordRequest r = request("spheres:dims=65535x65535x10", "orbit:frames=1", 4, 4);
  r.subcube_edge = 2;  // 32768 x 32768 x 5 sub-cubes
  r.out = (dir / "big.trace").string();
  try {
    vt::run_recording(r);
    ADD_FAILURE() << "a grid of 5 * 2^30 sub-cubes was accepted";
  } catch (const volmem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("more than 2^32 sub-cubes"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--subcube-edge"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(r.out));
  std::filesystem::remove_all(dir);
}

TEST(Streams, FailedRecordLeavesNoFile) {
  const auto dir = temp_dir("fail");
  vt::RecordRequest r = request("spheres:size=16", "orbit:frames=1", 16, 16);
  r.out = (dir / "bad.trace").string();
  r.transfer_spec = (dir / "missing.pbtxt").string();
  EXPECT_THROW(vt::run_recording(r), volmem::Error);
  r.transfer_spec.clear();
  r.subcube_edge = 3;
  EXPECT_THROW(vt::run_recording(r), volmem::Error);
  for (const auto& e : std::filesystem::directory_iterator(dir)) ADD_FAILURE() << "left behind: " << e.path();
  std::filesystem::remove_all(dir);
}

// Early termination: fewer samples; the image differs from the full one by at most the light the
// terminated rays could still have gathered (1 - threshold); accesses still match brute force.
TEST(Options, EarlyTerminationCutsSamplesWithinBound) {
  vt::RecordRequest r = request("marschner-lobb:size=32", "orbit:frames=2,elevation=15", 40, 40);
  Scene full(r);
  r.early_termination = true;
  r.termination_alpha = 0.9;
  Scene cut(r);
  const vt::RenderedFrame a = full.render(1), b = cut.render(1, 2);
  EXPECT_LT(b.trace.info.sample_count(), a.trace.info.sample_count() * 0.9);
  const volmem::ImageDiff d = volmem::compare_images(a.image, b.image);
  EXPECT_LE(d.max_abs_error, 1 - 0.9 + 1e-5);
  EXPECT_GT(d.differing_pixels, 0u);
  expect_subcubes_match_brute_force(b.trace, b.geometry.dims, 4);
  EXPECT_EQ(rerender_from_trace(cut, b.trace).rgba, b.image.rgba);
}

// Space leaping: skipped samples are exactly transparent, so the image is bit-identical with fewer
// samples; and no skipped sample had a non-transparent value (the full render's extra samples are all
// transparent: checked by the identical image and by the sample count dropping).
TEST(Options, SpaceLeapingSkipsOnlyTransparentSamples) {
  vt::RecordRequest r = request("spheres:size=40", "orbit:frames=2,elevation=15", 40, 40);
  Scene full(r);
  r.space_leaping = true;
  Scene leap(r);
  const vt::RenderedFrame a = full.render(0), b = leap.render(0, 2);
  EXPECT_LT(b.trace.info.sample_count(), a.trace.info.sample_count() * 0.8);
  EXPECT_EQ(a.image.rgba, b.image.rgba);
  expect_subcubes_match_brute_force(b.trace, b.geometry.dims, 4);
  EXPECT_LT(b.trace.info.subcube_touch_count(), a.trace.info.subcube_touch_count());
  EXPECT_EQ(rerender_from_trace(leap, b.trace).rgba, b.image.rgba);
}

// Shadows: a side light darkens what lies behind other material (less light), costs no voxel accesses
// (identical voxel stream) and still re-renders bit-identically from the trace (the light buffer is part
// of render_core's compositor).
TEST(Options, ShadowsAbsorbLightWithoutExtraAccesses) {
  vt::RecordRequest r = request("spheres:size=32,shells=6", "orbit:frames=1,elevation=10", 40, 40);
  Scene plain(r);
  plain.header.mutable_shading()->mutable_light_dir()->set_x(0.5);
  plain.header.mutable_shading()->mutable_light_dir()->set_z(1);
  plain.renderer = std::make_unique<vt::FrameRenderer>(*plain.volume, plain.header);
  r.shadows = true;
  Scene shadow(r);
  shadow.header.mutable_shading()->CopyFrom(plain.header.shading());
  shadow.renderer = std::make_unique<vt::FrameRenderer>(*shadow.volume, shadow.header);
  const vt::RenderedFrame a = plain.render(0), b = shadow.render(0, 2);
  EXPECT_EQ(volmem::hash_voxel_stream(a.trace), volmem::hash_voxel_stream(b.trace));
  double la = 0, lb = 0;
  for (size_t i = 0; i < a.image.rgba.size(); i += 4) {
    la += a.image.rgba[i];
    lb += b.image.rgba[i];
    EXPECT_LE(b.image.rgba[i], a.image.rgba[i] + 1e-6);
  }
  EXPECT_LT(lb, la * 0.98);
  EXPECT_EQ(rerender_from_trace(shadow, b.trace).rgba, b.image.rgba);
}

}  // namespace

// A 2048^3 procedural volume is never materialised: only the bricks the samples touch are evaluated.
TEST(Volume, HugeProceduralVolumeEvaluatesOnlyTouchedBricks) {
  vt::RecordRequest r = request("marschner-lobb:size=2048", "walkthrough", 24, 24);
  r.slice_spacing = 64;        // coarse, to keep the test fast; the laziness is what is tested
  r.max_rear_spacing = 256;
  Scene sc(r);
  const vt::RenderedFrame rf = sc.render(12, 2);
  EXPECT_GT(rf.trace.info.sample_count(), 100u);
  EXPECT_GT(sc.volume->bricks_built(), 0u);
  EXPECT_LT(sc.volume->bricks_built() * 50, sc.volume->brick_count()) << "evaluated too much of the volume";
  expect_subcubes_match_brute_force(rf.trace, rf.geometry.dims, 4);
}
