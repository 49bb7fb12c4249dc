// Size extremes (issue 7 item 2): volumes from 2^3 to 2048^3 (procedural, evaluated lazily brick by
// brick), odd and non-cubic dimensions, images from 1x1 to 4096x4096, and the fixed-point error bound at
// 2048^3.
//
// Fixed-point format (formats/trace_model.h): positions in voxel units with kFracBits = 16 fraction
// bits, int64 arithmetic. Per row the renderer rounds p0 and step once each to the nearest 2^-16, so
// column c is off the exact (double-precision) ray position by at most (1 + c) * 2^-17 voxel per axis:
// 2049 * 2^-17 = 0.0156 voxel at the far end of a 2048-long row, 0.25 voxel at the 32768-column grid
// limit. Positions stay below 2^27 (2048 * 2^16) here and fit int32 up to edges of 32767.
#include <chrono>
#include <cmath>
#include <numbers>

#include <gtest/gtest-spi.h>

#include "extremes_util.h"
#include "replay.h"

namespace extremes {
namespace {

// Volumes 2^3 .. 64^3 with an orbit-like camera and a small image (the renderer supersamples as the
// anti-aliasing rule demands): every geometry invariant holds at every size.
class VolumeSizes : public ::testing::TestWithParam<uint32_t> {};
TEST_P(VolumeSizes, GeometryInvariantsHold) {
  const uint32_t N = GetParam();
  Scene scene(request("marschner-lobb:size=" + std::to_string(N), 12, 12));
  const vt::RenderedFrame rf = scene.render(camera(2.2, 1.1, 2.6));
  const FrameCheck fc = check_frame(scene, rf);
  check_slice_coverage(scene, rf);
  EXPECT_GT(fc.samples, 0u);
  EXPECT_TRUE(image_finite(rf.image));
  // Anti-aliasing: the rear slice's sample spacing stays within one voxel.
  EXPECT_LE(rf.trace.info.geometry().rear_sample_spacing(), 1.0 + 1e-9);
}
INSTANTIATE_TEST_SUITE_P(Extremes, VolumeSizes, ::testing::Values(2u, 3u, 4u, 5u, 8u, 17u, 32u, 64u));

// The checker itself: a trace with a lost sample, a duplicated sample or a sample outside the volume
// must fail check_frame (otherwise every geometry case above would prove nothing).
TEST(Checker, DetectsLostDuplicatedAndOutsideSamples) {
  Scene scene(request("marschner-lobb:size=9", 8, 8));
  const vt::RenderedFrame good = scene.render(camera(2, 1, 2.5));
  auto failures = [&](const vt::RenderedFrame& f) {
    ::testing::TestPartResultArray results;
    {
      ::testing::ScopedFakeTestPartResultReporter reporter(
          ::testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
      check_frame(scene, f);
    }
    return results.size();
  };
  EXPECT_EQ(failures(good), 0);
  ASSERT_GT(good.trace.rows.size(), 2u);
  vt::RenderedFrame lost = good;  // one sample fewer at the end of a run
  lost.trace.runs[lost.trace.rows[1].run_begin].length -= 1;
  EXPECT_GT(failures(lost), 0);
  vt::RenderedFrame twice = good;  // a run shifted by one column overlaps its neighbour's first sample
  twice.trace.runs[twice.trace.rows[1].run_begin].begin += 1;
  EXPECT_GT(failures(twice), 0);
  vt::RenderedFrame outside = good;  // step pushed so the row runs out of the volume
  outside.trace.rows[1].step[0] += volmem::kFixedOne;
  EXPECT_GT(failures(outside), 0);
  vt::RenderedFrame bad_touch = good;  // a sub-cube first touch the voxel stream does not imply
  bad_touch.trace.touches[bad_touch.trace.rows[1].touch_begin].id ^= 1;
  EXPECT_GT(failures(bad_touch), 0);
}

// 2048^3 procedural volume, camera inside a corner looking along the diagonal with a narrow field of
// view: ~3500 slices, yet only the bricks the rays reach are ever evaluated (cheap: ~1 s).
TEST(Volume2048, WalkThroughIsLazy) {
  const auto t0 = std::chrono::steady_clock::now();
  Scene scene(request("marschner-lobb:size=2048", 16, 16));
  const vt::RenderedFrame rf = scene.render(corner_walk_camera(), 2);
  const FrameCheck fc = check_frame(scene, rf);
  EXPECT_GT(rf.trace.info.geometry().slice_count(), 3000u);
  EXPECT_GT(fc.samples, 100000u);
  EXPECT_LT(scene.volume->bricks_built(), scene.volume->brick_count() / 500)
      << "bricks are evaluated that no ray reaches";
  EXPECT_TRUE(image_finite(rf.image));
  TempDir dir;
  std::vector<vt::RenderedFrame> frames{rf};
  write_trace(dir.file("big.trace"), scene.header, frames);
  volmem::TraceReader reader(dir.file("big.trace"));  // validates every sample against 2048^3
  EXPECT_EQ(reader.read_frame(0, {}).info.sample_count(), fc.samples);
  std::printf("2048^3 walk-through: %llu samples, %llu bricks of %llu built, %.2f s\n",
              (unsigned long long)fc.samples, (unsigned long long)scene.volume->bricks_built(),
              (unsigned long long)scene.volume->brick_count(), seconds_since(t0));
}

// The error bound at the far end of a 2048-long row of a 2048^3 volume, on a view rotated so no step
// is a round number: every recorded position is within (1 + c) 2^-17 of the double-precision ray, and
// the base voxel floor(p) differs from the exact one only where the exact position is within that bound
// of a voxel boundary.
TEST(FixedPoint, ErrorBoundAtTheEndOfA2048Row) {
  vt::RecordRequest req = request("marschner-lobb:size=2048", 2048, 4);
  req.slice_spacing = 512;  // 4 slices are enough; the row length is what matters
  Scene scene(req);
  const double a = 0.3, b = 0.2;  // radians about y and x
  pb::Camera cam = camera(3 * std::sin(a) * std::cos(b), 3 * std::sin(b), 3 * std::cos(a) * std::cos(b));
  cam.set_projection(pb::Camera::PARALLEL);
  cam.set_parallel_height(2.0 * 4 / 2048);  // the 2048 columns span the volume's width
  const vt::RenderedFrame rf = scene.render(cam);
  const pb::SliceGeometry& g = rf.trace.info.geometry();
  ASSERT_EQ(g.supersample(), 1u);
  uint32_t longest = 0;
  double worst_ratio = 0;
  uint64_t base_mismatch = 0;
  for (const volmem::RowRecord& r : rf.trace.rows)
    volmem::for_each_sample(rf.trace, r, [&](uint32_t c, int64_t x, int64_t y, int64_t z) {
      double q[3];
      exact_position(g, r.slice, r.v, c, q);
      const int64_t p[3] = {x, y, z};
      for (int k = 0; k < 3; ++k) {
        const double err = std::fabs(double(p[k]) / volmem::kFixedOne - q[k]);
        worst_ratio = std::max(worst_ratio, err / position_error_bound(c));
        const bool near_boundary = std::fabs(q[k] - std::round(q[k])) <= position_error_bound(c);
        if (!near_boundary && (p[k] >> volmem::kFracBits) != int64_t(std::floor(q[k]))) ++base_mismatch;
        EXPECT_LT(p[k], int64_t{1} << 31);
      }
      longest = std::max(longest, c);
    });
  EXPECT_GE(longest, 1900u) << "the row should run (almost) across the volume";
  EXPECT_LE(worst_ratio, 1.0) << "a position broke the (1 + c) 2^-17 bound";
  EXPECT_EQ(base_mismatch, 0u);
  std::printf("2048-long rows: last column %u, worst error %.3f of the bound (%.4f voxel at c = 2047)\n", longest,
              worst_ratio, position_error_bound(2047));
}

// Images 1x1 (one pixel, heavily supersampled to honour the anti-aliasing rule) and extreme aspect.
TEST(ImageSize, OnePixel) {
  Scene scene(request("marschner-lobb:size=16", 1, 1));
  const vt::RenderedFrame rf = scene.render(camera(0.5, 0.4, 3));
  const FrameCheck fc = check_frame(scene, rf);
  EXPECT_GT(fc.samples, 0u);
  EXPECT_GT(rf.trace.info.geometry().supersample(), 1u);
  ASSERT_EQ(rf.image.width, 1u);
  ASSERT_EQ(rf.image.height, 1u);
  EXPECT_TRUE(image_finite(rf.image));
  EXPECT_GT(rf.image.rgba[3], 0.f);
  EXPECT_LE(rf.image.rgba[3], 1.f);
}

TEST(ImageSize, ExtremeAspect4096x1) {
  Scene scene(request("marschner-lobb:size=8", 4096, 1));
  const vt::RenderedFrame rf = scene.render(camera(0.1, 0.05, 3));
  check_frame(scene, rf);
  EXPECT_EQ(rf.image.width, 4096u);
  EXPECT_TRUE(image_finite(rf.image));
}

TEST(ImageSize, TooSmallForAntiAliasingIsRefusedClearly) {
  // A 2048^3 volume seen whole in a 4x4 image needs a supersample far above the limit.
  Scene scene(request("marschner-lobb:size=2048", 4, 4));
  std::string message;
  try {
    scene.render(camera(0, 0, 6.5));
  } catch (const volmem::Error& err) {
    message = err.what();
  }
  EXPECT_NE(message.find("anti-aliasing"), std::string::npos) << "expected a clear refusal, got: " << message;
}

}  // namespace
}  // namespace extremes
