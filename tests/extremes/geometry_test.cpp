// Geometry extremes (issue 7 item 1): axis-aligned views, views 1e-6 rad off an axis, the worst-case slice
// family z = x + y - N/2, the camera inside the volume and on its boundary, a near plane cutting the
// volume, a quasi-parallel (0.01 deg) and a wide (120 deg) field of view, parallel projection.
// Every case checks (check_frame): samples inside the volume, each grid point sampled at most once,
// the samples equal to an independent brute-force count of grid points inside the clipped frustum,
// recorded positions within the fixed-point error bound of the double-precision ray, the sub-cube
// stream equal to the sets derived from the voxel stream, the slices covering the volume, and the same
// trace and image with 1, 2 and 3 threads (tile borders). The trace is written and read back (the
// reader validates every sample and id) and replayed: replay's sub-cube counts agree with tracegen's.
#include <cmath>
#include <numbers>

#include "extremes_util.h"
#include "replay.h"

namespace extremes {
namespace {

constexpr double kPi = std::numbers::pi;

struct GeometryCase {
  std::string name;
  pb::Camera cam;
  std::string volume = "marschner-lobb:size=17";  // odd edge: the sub-cube grid has a partial layer
  uint32_t width = 24, height = 20;
};

// Replays the frames (oracle prefetch, correctly sized banks) and checks replay's view of the sub-cubes.
void replay_agrees(const std::string& trace_path, const std::vector<FrameCheck>& checks, uint32_t n) {
  volmem::TraceReader reader(trace_path);
  for (const char* mode : {"ORACLE", "GEOMETRIC"}) {
    pb::MemoryConfig cfg = volmem::replay::load_memory_config(memory_config("paper"), {});
    cfg.set_subcube_edge(n);
    cfg.mutable_prefetch()->set_mode(std::string(mode) == "ORACLE" ? pb::PrefetchConfig::ORACLE
                                                                   : pb::PrefetchConfig::GEOMETRIC);
    volmem::replay::validate_memory_config(cfg, "test");
    volmem::replay::ReplayOptions opt;
    opt.threads = 1;
    const pb::ReplayReport rep = volmem::replay::run_replay(reader, cfg, opt);
    ASSERT_EQ(size_t(rep.frames_size()), checks.size());
    for (int f = 0; f < rep.frames_size(); ++f) {
      const pb::FrameStats& s = rep.frames(f);
      SCOPED_TRACE(std::string(mode) + " frame " + std::to_string(f));
      EXPECT_EQ(s.samples(), checks[f].samples);
      EXPECT_EQ(s.subcubes_touched(), checks[f].distinct_subcubes) << "replay read other sub-cubes than tracegen recorded";
      EXPECT_GE(s.subcube_fills(), s.subcubes_touched());
      EXPECT_EQ(s.hazards(), 0u);
      EXPECT_GE(s.cycles(), s.ideal_cycles());
      // The geometric prefetcher scan-converts the slice itself: it must cover every sub-cube tracegen
      // recorded, so no fill is ever demanded late.
      if (std::string(mode) == "GEOMETRIC") {
        EXPECT_EQ(s.stall_cycles().demand_miss(), 0u);
      }
    }
  }
}

class Geometry : public ::testing::TestWithParam<GeometryCase> {};

TEST_P(Geometry, SamplesInsideOnceAndAgreeingStreams) {
  const GeometryCase& gc = GetParam();
  vt::RecordRequest req = request(gc.volume, gc.width, gc.height);
  Scene scene(req);
  vt::RenderedFrame one = scene.render(gc.cam, 1);
  const FrameCheck fc = check_frame(scene, one);
  check_slice_coverage(scene, one);
  EXPECT_GT(fc.samples, 0u) << "the view sees nothing; the case would test nothing";
  if (std::getenv("EXTREMES_VERBOSE"))
    std::printf("%s: samples %llu brute %llu surely %llu possibly %llu subcubes %llu maxslice %u maxerr %.3g k %u slices %u\n", gc.name.c_str(), (unsigned long long)fc.samples, (unsigned long long)fc.brute_force, (unsigned long long)fc.surely_inside, (unsigned long long)fc.possibly_inside, (unsigned long long)fc.distinct_subcubes, fc.max_subcubes_per_slice, fc.max_position_error, one.trace.info.geometry().supersample(), one.trace.info.geometry().slice_count());
  for (uint32_t threads : {2u, 3u}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    expect_same_frame(one, scene.render(gc.cam, threads));
  }
  EXPECT_TRUE(image_finite(one.image));

  TempDir dir;
  std::vector<vt::RenderedFrame> frames;
  frames.push_back(std::move(one));
  write_trace(dir.file("g.trace"), scene.header, frames);
  volmem::TraceReader reader(dir.file("g.trace"));
  const volmem::FrameTrace back = reader.read_frame(0, {});
  EXPECT_EQ(back.info.sample_count(), fc.samples);
  EXPECT_EQ(back.info.voxel_hash(), frames[0].trace.info.voxel_hash());
  replay_agrees(dir.file("g.trace"), {fc}, req.subcube_edge);
}

std::vector<GeometryCase> cases() {
  std::vector<GeometryCase> v;
  // The six axis-aligned views (up must not be parallel to the view: +-y views use up = z).
  v.push_back({"axis_plus_x", camera(3, 0, 0)});
  v.push_back({"axis_minus_x", camera(-3, 0, 0)});
  v.push_back({"axis_plus_y", camera(0, 3, 0, 0, 0, 0, 0, 0, 1)});
  v.push_back({"axis_minus_y", camera(0, -3, 0, 0, 0, 0, 0, 0, 1)});
  v.push_back({"axis_plus_z", camera(0, 0, 3)});
  v.push_back({"axis_minus_z", camera(0, 0, -3)});
  v.push_back({"axis_plus_z_parallel", parallel(camera(0, 0, 3))});
  // 1e-6 rad off an axis: the DDA steps are almost 0 along two axes, the worst case for rounding.
  const double e = 1e-6;
  v.push_back({"off_axis_x", camera(3 * std::cos(e), 3 * std::sin(e), 0)});
  v.push_back({"off_axis_z", camera(3 * std::sin(e), 0, 3 * std::cos(e))});
  v.push_back({"off_axis_z_twice", camera(3 * std::sin(e), 3 * std::sin(e), 3 * std::cos(e))});
  v.push_back({"off_axis_z_parallel", parallel(camera(3 * std::sin(e), 0, 3 * std::cos(e)))});
  // Slices z = x + y - N/2: view direction along the plane normal (1,1,-1) (parallel and perspective).
  v.push_back({"worst_slice_family_parallel", parallel(camera(-2, -2, 2), 3.6)});
  v.push_back({"worst_slice_family_perspective", camera(-2.5, -2.5, 2.5)});
  // Camera inside the volume, exactly on a face, exactly on a corner; on the face looking out.
  v.push_back({"inside", camera(0.1, -0.2, 0.15, 1, 0.3, -0.5)});
  v.push_back({"inside_wide", with_fov(camera(0.05, 0.05, 0.05, -1, -0.7, -0.3), 120)});
  v.push_back({"on_face", camera(0, 0, 1)});
  v.push_back({"on_corner", camera(1, 1, 1)});
  v.push_back({"on_face_parallel", parallel(camera(0, 0, 1))});
  // Near plane cutting the volume (2.7 of the 3 units to the centre: only the back 0.7 + 1 remain).
  v.push_back({"near_plane_cuts", with_near(camera(0, 0.3, 3), 2.7)});
  // Field of view near 0 (quasi-parallel) and very wide.
  v.push_back({"fov_0_01deg", with_fov(camera(0.01, 0.02, 3), 0.01)});
  v.push_back({"fov_120deg", with_fov(camera(0.4, 0.3, 1.6), 120)});
  // Non-cubic, odd dimensions.
  GeometryCase odd{"odd_dims_7x33x64", camera(2.5, 1.2, 2.0)};
  odd.volume = "marschner-lobb:dims=7x33x64";
  v.push_back(odd);
  GeometryCase odd_axis{"odd_dims_axis_x", camera(3, 0, 0)};
  odd_axis.volume = "marschner-lobb:dims=7x33x64";
  v.push_back(odd_axis);
  // A 2^3 volume: one cell, only samples with 0 <= p < 1.
  GeometryCase tiny{"volume_2cubed", camera(2, 1.5, 2.5)};
  tiny.volume = "marschner-lobb:size=2";
  v.push_back(tiny);
  return v;
}

INSTANTIATE_TEST_SUITE_P(Extremes, Geometry, ::testing::ValuesIn(cases()),
                         [](const auto& info) { return info.param.name; });

// The worst-case family of DESIGN §2.4 needs up to 4 layers of sub-cubes per slice, an axis-aligned view
// at most 2 (the footprint is 2 voxels deep); the paper's bank bound N^2*4n voxels = 4 (N/n)^2 sub-cubes
// must hold for both.
TEST(GeometryBound, WorstSliceFamilyNeedsMoreLayersThanAxisViewButStaysInBound) {
  const uint32_t N = 32, n = 4, G = N / n;
  Scene scene(request("marschner-lobb:size=32", 48, 48));
  const FrameCheck axis = check_frame(scene, scene.render(parallel(camera(0, 0, 3), 3.6)));
  const FrameCheck worst = check_frame(scene, scene.render(parallel(camera(-2, -2, 2), 3.6)));
  EXPECT_LE(axis.max_subcubes_per_slice, 2 * G * G);
  EXPECT_LE(worst.max_subcubes_per_slice, 4 * G * G) << "the paper's bound N^2*4n is broken";
  EXPECT_GT(worst.max_subcubes_per_slice, 2 * G * G) << "the diagonal family should need > 2 layers";
}

// A near plane cutting the volume: no sample in front of it; the first slice lies on it.
TEST(GeometryNear, NoSampleInFrontOfTheNearPlane) {
  Scene scene(request("marschner-lobb:size=17", 24, 20));
  const pb::Camera cam = with_near(camera(0, 0.3, 3), 2.7);
  const vt::RenderedFrame rf = scene.render(cam);
  const FrameCheck fc = check_frame(scene, rf);
  const double scale = 8.0;  // (17 - 1) / 2: normalised -> index units
  EXPECT_NEAR(rf.trace.info.geometry().first_slice_depth(), 2.7 * scale, 1e-9);
  EXPECT_GE(fc.min_depth, 2.7 * scale - 1e-3);
}

// Facing away from the volume from its boundary: no slice, no sample, and a valid (empty) frame.
TEST(GeometryBoundary, OnTheFaceLookingOutTakesNoSample) {
  Scene scene(request("marschner-lobb:size=17", 24, 20));
  const vt::RenderedFrame rf = scene.render(camera(0, 0, 1, 0, 0, 3));
  EXPECT_EQ(rf.trace.info.sample_count(), 0u);
  EXPECT_EQ(rf.trace.rows.size(), 0u);
  for (float f : rf.image.rgba) EXPECT_EQ(f, 0.f);
  TempDir dir;
  std::vector<vt::RenderedFrame> frames{rf};
  write_trace(dir.file("e.trace"), scene.header, frames);
  volmem::TraceReader reader(dir.file("e.trace"));
  EXPECT_EQ(reader.read_frame(0, {}).info.sample_count(), 0u);
  pb::MemoryConfig cfg = volmem::replay::load_memory_config(memory_config("paper"), {});
  volmem::replay::ReplayOptions opt;
  opt.threads = 1;
  const pb::ReplayReport rep = volmem::replay::run_replay(reader, cfg, opt);
  EXPECT_EQ(rep.totals().cycles(), 0u);
  EXPECT_EQ(rep.totals().subcube_fills(), 0u);
  EXPECT_TRUE(std::isfinite(rep.totals().fps()) || rep.totals().fps() == 0);
}

// Quasi-parallel: with a 0.01 deg field of view the per-column step barely changes from the front slice
// to the back one, yet it must still grow exactly in proportion to the slice depth.
TEST(GeometryFov, QuasiParallelStepScalesWithDepth) {
  Scene scene(request("marschner-lobb:size=17", 24, 20));
  const vt::RenderedFrame rf = scene.render(with_fov(camera(0.01, 0.02, 3), 0.01));
  ASSERT_GE(rf.trace.rows.size(), 2u);
  const volmem::RowRecord &a = rf.trace.rows.front(), &b = rf.trace.rows.back();
  const pb::SliceGeometry& g = rf.trace.info.geometry();
  const double da = g.first_slice_depth() + a.slice * g.slice_spacing();
  const double db = g.first_slice_depth() + b.slice * g.slice_spacing();
  ASSERT_NE(a.step[0], 0);
  EXPECT_NEAR(double(b.step[0]) / double(a.step[0]), db / da, 2.0 / std::fabs(double(a.step[0])));
  // 0.01 deg over 24 columns: the step is ~1e-4 voxel = ~7 fixed-point units, still non-zero.
  EXPECT_GT(std::llabs(a.step[0]), 0);
}

}  // namespace
}  // namespace extremes
