// The two framings of the image data set (DESIGN §2.1): FIT (whole volume in view, k x k supersampling,
// the default) and PAPER (a cube of N^3 samples at the volume's own resolution, rear slice at the
// anti-aliasing limit, volume cropped). Geometry, sample counts, header field, CLI flag and errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <functional>

#include "geometry.h"
#include "status.h"
#include "test_util.h"
#include "trace_io.h"
#include "trace_model.h"

namespace {

using namespace tgtest;
namespace pb = volmem::pb;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const volmem::Error& e) {
    return e.what();
  }
  return "";
}

vt::RecordRequest paper_request(const std::string& volume, const std::string& path, uint32_t n) {
  vt::RecordRequest r = request(volume, path, n, n);
  r.framing = pb::RendererSettings::PAPER;
  return r;
}

double len3(const double a[3]) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

// World position (index * rel, here isotropic) of fixed-point p.
void world_of(const int64_t p[3], double out[3]) {
  for (int a = 0; a < 3; ++a) out[a] = double(p[a]) / double(volmem::kFixedOne);
}

// Grid points of the image data set inside the sampled box [0, N-1)^3, counted in double from the
// frame's own axes (independent of the fixed-point DDA and the integer clipping).
uint64_t brute_force_inside(const vt::FrameGeometry& g) {
  uint64_t inside = 0;
  for (uint32_t s = 0; s < g.slices; ++s) {
    const double d = g.first_depth + s * g.spacing;
    for (uint32_t r = 0; r < g.grid_h; ++r)
      for (uint32_t c = 0; c < g.grid_w; ++c) {
        const double x = ((2.0 * c + 1) / g.grid_w - 1), y = (1 - (2.0 * r + 1) / g.grid_h);
        bool in = true;
        for (int a = 0; a < 3; ++a) {
          const double p = g.perspective ? g.eye[a] + d * (g.dir[a] + x * g.tan_x * g.u[a] + y * g.tan_y * g.v[a])
                                         : g.eye[a] + d * g.dir[a] + x * g.half_w * g.u[a] + y * g.half_h * g.v[a];
          in = in && p >= 0 && p < double(g.dims[a]) - 1;
        }
        inside += in;
      }
  }
  return inside;
}

constexpr uint32_t kN = 32;
const std::string kVolume = "shepp-logan:size=32";

// Axis-aligned parallel view: the image data set is the voxel lattice itself. N slices of N x N samples
// at the voxel positions 0..N-1; the samples on the three far faces (position N-1 on some axis) lie on
// the edge of the sampled box [0, N-1) (their 2x2x2 neighbourhood would leave the volume) and are
// clipped as in FIT, so (N-1)^3 of the N^3 samples are taken.
TEST(PaperFraming, AxisAlignedParallelIsTheVoxelLattice) {
  const Scene sc(paper_request(kVolume, "orbit:frames=2,parallel=1,elevation=0,sweep=60", kN));
  const vt::RenderedFrame f = sc.render(0);
  const vt::FrameGeometry& g = f.geometry;
  EXPECT_EQ(g.k, 1u);
  EXPECT_EQ(g.grid_w, kN);
  EXPECT_EQ(g.grid_h, kN);
  EXPECT_EQ(g.slices, kN);
  EXPECT_EQ(uint64_t(g.grid_w) * g.grid_h * g.slices, uint64_t(kN) * kN * kN);
  EXPECT_EQ(g.slice.supersample(), 1u);
  EXPECT_DOUBLE_EQ(g.slice.slice_spacing(), 1.0);
  EXPECT_DOUBLE_EQ(g.slice.rear_sample_spacing(), 1.0);
  // every grid sample sits exactly on a voxel: step one voxel along x, p0 on the integer lattice
  std::array<uint32_t, kN * kN * kN> hits{};
  for (uint32_t s = 0; s < g.slices; ++s)
    for (uint32_t r = 0; r < g.grid_h; ++r) {
      int64_t p0[3], step[3];
      g.row_dda(s, r, p0, step);
      ASSERT_EQ(step[0], volmem::kFixedOne);
      ASSERT_EQ(step[1], 0);
      ASSERT_EQ(step[2], 0);
      for (int a = 0; a < 3; ++a) ASSERT_EQ(p0[a] % volmem::kFixedOne, 0) << "slice " << s << " row " << r;
      const int64_t x = p0[0] >> 16, y = p0[1] >> 16, z = p0[2] >> 16;
      ASSERT_EQ(x, 0);
      ASSERT_TRUE(y >= 0 && y < kN && z >= 0 && z < kN);
      for (uint32_t c = 0; c < kN; ++c) hits[(z * kN + y) * kN + c]++;
    }
  for (uint32_t h : hits) ASSERT_EQ(h, 1u) << "each voxel position is exactly one grid sample";
  EXPECT_EQ(f.trace.info.sample_count(), uint64_t(kN - 1) * (kN - 1) * (kN - 1));
  EXPECT_EQ(f.trace.info.sample_count(), brute_force_inside(g));
}

// 30 degrees: a rotated box of N^3 samples centred on the volume, clipped to it; spacing one voxel in
// every slice and between slices.
TEST(PaperFraming, RotatedParallelIsACentredBoxAtVoxelSpacing) {
  const Scene sc(paper_request(kVolume, "paper", kN));
  ASSERT_EQ(sc.cameras.size(), 2u);
  const vt::RenderedFrame f = sc.render(1);
  const vt::FrameGeometry& g = f.geometry;
  EXPECT_NEAR(std::fabs(g.dir[0]), 0.5, 1e-12);  // azimuth 30 degrees about y
  ASSERT_EQ(g.slices, kN);
  ASSERT_EQ(g.grid_w, kN);
  ASSERT_EQ(g.grid_h, kN);
  const double centre = (kN - 1) / 2.0;
  double mean[3] = {0, 0, 0};
  for (uint32_t s = 0; s < g.slices; ++s) {
    for (uint32_t r = 0; r < g.grid_h; ++r) {
      int64_t p0[3], step[3], p1[3], s1[3];
      g.row_dda(s, r, p0, step);
      double st[3];
      world_of(step, st);
      ASSERT_NEAR(len3(st), 1.0, 2.0 / volmem::kFixedOne) << "slice " << s;
      if (r + 1 < g.grid_h) {
        g.row_dda(s, r + 1, p1, s1);
        double d[3];
        for (int a = 0; a < 3; ++a) d[a] = double(p1[a] - p0[a]) / volmem::kFixedOne;
        ASSERT_NEAR(len3(d), 1.0, 2.0 / volmem::kFixedOne) << "slice " << s << " row " << r;
      }
      if (s + 1 < g.slices) {
        g.row_dda(s + 1, r, p1, s1);
        double d[3];
        for (int a = 0; a < 3; ++a) d[a] = double(p1[a] - p0[a]) / volmem::kFixedOne;
        ASSERT_NEAR(len3(d), 1.0, 2.0 / volmem::kFixedOne) << "slice " << s << " row " << r;
      }
      for (int a = 0; a < 3; ++a) mean[a] += double(p0[a]) / volmem::kFixedOne + (kN - 1) / 2.0 * st[a];
    }
  }
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(mean[a] / (g.slices * g.grid_h), centre, 1e-3) << "axis " << a;
  const uint64_t n = f.trace.info.sample_count();
  EXPECT_LE(n, uint64_t(kN) * kN * kN);
  EXPECT_LT(n, uint64_t(kN - 1) * (kN - 1) * (kN - 1));  // the corners of the rotated box are cropped
  EXPECT_GT(n, uint64_t(kN) * kN * kN / 2);
  const uint64_t brute = brute_force_inside(g);  // positions rounded once to 2^-16: boundary ties only
  EXPECT_NEAR(double(n), double(brute), 0.002 * double(brute));
}

// Perspective: the rearmost slice has one sample per voxel, nearer slices are denser; the stack is
// centred on the volume centre and has N slices at spacing 1.
TEST(PaperFraming, PerspectiveRearSliceAtTheLimit) {
  const Scene sc(paper_request(kVolume, "orbit:frames=3,elevation=20,framing=paper", kN));
  for (uint32_t frame = 0; frame < 3; ++frame) {
    const vt::RenderedFrame f = sc.render(frame);
    const vt::FrameGeometry& g = f.geometry;
    ASSERT_TRUE(g.perspective);
    ASSERT_EQ(g.slices, kN);
    ASSERT_EQ(g.k, 1u);
    EXPECT_NEAR(g.slice.rear_sample_spacing(), 1.0, 1e-12);
    // centre of the stack at the depth of the volume centre
    double c[3];
    for (int a = 0; a < 3; ++a) c[a] = (kN - 1) / 2.0 - g.eye[a];
    const double dc = c[0] * g.dir[0] + c[1] * g.dir[1] + c[2] * g.dir[2];
    EXPECT_NEAR(g.first_depth + (g.slices - 1) / 2.0, dc, 1e-9);
    double prev = 0;
    for (uint32_t s = 0; s < g.slices; ++s) {
      int64_t p0[3], step[3], p1[3], s1[3];
      g.row_dda(s, kN / 2, p0, step);
      g.row_dda(s, kN / 2 + 1, p1, s1);
      double st[3], dv[3];
      world_of(step, st);
      for (int a = 0; a < 3; ++a) dv[a] = double(p0[a] - p1[a]) / volmem::kFixedOne;
      const double spacing = len3(st);
      EXPECT_NEAR(len3(dv), spacing, 2.0 / volmem::kFixedOne);  // square samples
      if (s > 0) {
        EXPECT_GT(spacing, prev) << "slice " << s;  // slices grow with distance
      }
      prev = spacing;
      if (s + 1 == g.slices) {
        EXPECT_NEAR(spacing, 1.0, 1.0 / volmem::kFixedOne) << "rear slice";
      }
      if (s == 0) {
        EXPECT_LT(spacing, 0.99) << "front slice";
      }
    }
    EXPECT_GT(f.trace.info.sample_count(), 0u);
    EXPECT_LT(f.trace.info.sample_count(), uint64_t(kN) * kN * kN);
  }
}

// FIT keeps the whole volume in view of the default orbit and supersamples to meet the rear-spacing
// rule: far more samples than the paper's image data set of the same camera.
TEST(PaperFraming, FitIsTheDenserScene) {
  const Scene fit(request(kVolume, "orbit:frames=1", kN, kN));
  const Scene paper(paper_request(kVolume, "orbit:frames=1", kN));
  const vt::RenderedFrame a = fit.render(0), b = paper.render(0);
  EXPECT_GT(a.geometry.k, 1u);
  EXPECT_GT(a.trace.info.sample_count(), 2 * b.trace.info.sample_count());
}

// Non-cubic volumes: a cube of N^3 with N the longest edge; the image must be N x N.
TEST(PaperFraming, NonCubicVolumeUsesTheLongestEdge) {
  const auto src = volmem::open_volume("spheres:dims=40x24x16");
  EXPECT_EQ(vt::paper_edge(src->info()), 40u);
  const Scene sc(paper_request("spheres:dims=40x24x16", "orbit:frames=1,parallel=1,elevation=0,framing=paper", 40));
  const vt::RenderedFrame f = sc.render(0);
  EXPECT_EQ(f.geometry.grid_w, 40u);
  EXPECT_EQ(f.geometry.slices, 40u);
  EXPECT_EQ(f.trace.info.sample_count(), uint64_t(39) * 23 * 15);  // every voxel cell, as for cubes
  // the image must match
  vt::RecordRequest bad = paper_request("spheres:dims=40x24x16", "orbit:frames=1,framing=paper", 40);
  bad.width = 24;
  const std::string e = error_of([&] { vt::make_header(bad, src->info()); });
  EXPECT_NE(e.find("40x40"), std::string::npos) << e;
  // without an explicit image the framing picks N x N
  bad.image_from_framing = true;
  const pb::TraceHeader h = vt::make_header(bad, src->info());
  EXPECT_EQ(h.renderer().image_width(), 40u);
  EXPECT_EQ(h.renderer().image_height(), 40u);
}

TEST(PaperFraming, SelectorPrecedenceAndErrors) {
  const auto src = volmem::open_volume(kVolume);
  // path field (file and inline key) selects PAPER; the request (--framing) overrides either way
  EXPECT_EQ(vt::load_camera_path("paper").framing(), pb::RendererSettings::PAPER);
  EXPECT_EQ(vt::load_camera_path("orbit:framing=paper").framing(), pb::RendererSettings::PAPER);
  EXPECT_EQ(vt::load_camera_path("orbit:framing=fit").framing(), pb::RendererSettings::FIT);
  EXPECT_FALSE(vt::load_camera_path("orbit").has_framing());
  vt::RecordRequest r = request(kVolume, "paper", kN, kN);
  EXPECT_EQ(vt::make_header(r, src->info()).renderer().framing(), pb::RendererSettings::PAPER);
  r.framing = pb::RendererSettings::FIT;
  EXPECT_EQ(vt::make_header(r, src->info()).renderer().framing(), pb::RendererSettings::FIT);
  r.path_spec = "orbit";
  r.framing = pb::RendererSettings::PAPER;
  EXPECT_EQ(vt::make_header(r, src->info()).renderer().framing(), pb::RendererSettings::PAPER);
  // FIT writes no framing field at all (traces byte-identical to those written before the field)
  r.framing.reset();
  EXPECT_FALSE(vt::make_header(r, src->info()).renderer().has_framing());
  // errors
  std::string e = error_of([] { vt::load_camera_path("orbit:framing=cubic"); });
  EXPECT_NE(e.find("framing"), std::string::npos) << e;
  EXPECT_NE(e.find("fit, paper"), std::string::npos) << e;
  e = error_of([] { vt::parse_framing("--framing", "zoom"); });
  EXPECT_NE(e.find("--framing"), std::string::npos) << e;
  EXPECT_NE(e.find("fit, paper"), std::string::npos) << e;
  EXPECT_EQ(vt::parse_framing("--framing", "paper"), pb::RendererSettings::PAPER);
  EXPECT_EQ(vt::parse_framing("--framing", "FIT"), pb::RendererSettings::FIT);
  vt::RecordRequest p = paper_request(kVolume, "orbit", kN);
  p.slice_spacing = 0.5;
  e = error_of([&] { vt::make_header(p, src->info()); });
  EXPECT_NE(e.find("--slice-spacing"), std::string::npos) << e;
  p.slice_spacing = 1;
  p.max_rear_spacing = 2;
  e = error_of([&] { vt::make_header(p, src->info()); });
  EXPECT_NE(e.find("--max-rear-spacing"), std::string::npos) << e;
  // the geometry refuses a mismatched image too (library users that bypass make_header)
  pb::RendererSettings rs;
  rs.set_framing(pb::RendererSettings::PAPER);
  rs.set_image_width(kN);
  rs.set_image_height(kN + 1);
  e = error_of([&] { vt::compute_geometry(src->info(), vt::resolve_cameras(vt::load_camera_path("orbit"), "o")[0], rs); });
  EXPECT_NE(e.find("32x32"), std::string::npos) << e;
}

TEST(PaperFraming, ShippedPaperPathsHitTheirAngles) {
  const auto az = [](const pb::Camera& c) { return std::atan2(c.position().x(), c.position().z()) * 180 / M_PI; };
  const pb::CameraPath p = vt::load_camera_path("paper");
  const auto cams = vt::resolve_cameras(p, "paper");
  ASSERT_EQ(cams.size(), 2u);
  EXPECT_NEAR(az(cams[0]), 0, 1e-12);
  EXPECT_NEAR(az(cams[1]), 30, 1e-12);
  const pb::CameraPath v = vt::load_camera_path("paper-views");
  EXPECT_EQ(v.framing(), pb::RendererSettings::PAPER);
  const auto vc = vt::resolve_cameras(v, "paper-views");
  ASSERT_EQ(vc.size(), 3u);
  const double want[3] = {0, 30, 45};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(az(vc[i]), want[i], 1e-9) << i;
    EXPECT_NEAR(vc[i].position().y(), 0, 1e-12) << i;
    EXPECT_EQ(vc[i].projection(), pb::Camera::PARALLEL) << i;
  }
}

// The trace says which framing ran; tracegen info shows it; the CLI flag overrides the path and bad
// values are refused with exit status 2.
struct Cli {
  int code;
  std::string out;
};
Cli run(const std::string& args) {
  const std::string cmd = std::string(VOLMEM_TRACEGEN_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  Cli r{-1, ""};
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(PaperFraming, TraceHeaderAndCli) {
  const auto dir = temp_dir("framing");
  const std::string paper = (dir / "paper.trace").string(), fit = (dir / "fit.trace").string();
  Cli r = run("record --volume shepp-logan:size=16 --path orbit:frames=1,parallel=1,elevation=0 --framing paper "
              "--threads 2 --quiet --out " + paper);
  ASSERT_EQ(r.code, 0) << r.out;
  {
    volmem::TraceReader t(paper);
    EXPECT_EQ(t.header().renderer().framing(), pb::RendererSettings::PAPER);
    EXPECT_EQ(t.header().renderer().image_width(), 16u);  // N x N chosen by the framing
    EXPECT_EQ(t.read_frame_info(0).sample_count(), 15u * 15 * 15);
  }
  r = run("info " + paper);
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("framing:    paper"), std::string::npos) << r.out;
  r = run("info --json " + paper);
  EXPECT_NE(r.out.find("\"framing\": \"PAPER\""), std::string::npos) << r.out;
  // the flag overrides the path's field
  r = run("record --volume shepp-logan:size=16 --path paper --framing fit --image 16x16 --quiet --out " + fit);
  ASSERT_EQ(r.code, 0) << r.out;
  {
    volmem::TraceReader t(fit);
    EXPECT_EQ(t.header().renderer().framing(), pb::RendererSettings::FIT);
    // FIT: slices over the whole depth of the volume seen at 30 degrees (15 (cos 30 + sin 30) = 20.5)
    EXPECT_EQ(t.read_frame_info(1).geometry().slice_count(), 21u);
  }
  r = run("info " + fit);
  EXPECT_NE(r.out.find("framing:    fit"), std::string::npos) << r.out;
  r = run("info --json " + fit);
  EXPECT_NE(r.out.find("\"framing\": \"FIT\""), std::string::npos) << r.out;
  // bad values: exit 2, one clear line, no trace
  const std::string none = (dir / "none.trace").string();
  r = run("record --volume shepp-logan:size=16 --path orbit:frames=1 --framing papr --out " + none);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--framing"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("fit, paper"), std::string::npos) << r.out;
  r = run("render --volume shepp-logan:size=16 --path orbit:frames=1 --framing paper --image 20x16 --png-dir " +
          (dir / "png").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("16x16"), std::string::npos) << r.out;
  r = run("record --volume shepp-logan:size=16 --path orbit:frames=1,framing=zoom --out " + none);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("framing"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(none));
  std::filesystem::remove_all(dir);
}

}  // namespace
