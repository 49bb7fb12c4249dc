// Marschner-Lobb: the test signal for reconstruction quality. Two checks:
//  1. Normals: the shading normal (from the analytic gradient of the trilinear interpolant of the same 8
//     voxels) agrees with the analytic ML gradient. We read the normal back through the shading itself:
//     with ambient 0, diffuse 1, no specular and a white opaque-ish transfer function, a sample's colour
//     divided by its opacity is |n . l|; three axis lights give |n_x|, |n_y|, |n_z|. A wrong gradient
//     (swapped axes, missing fraction weights, one-sided differences, wrong spacing scale) fails.
//  2. Symmetry: ML is rotationally symmetric about z; looking down the z axis with a headlight the image
//     must be symmetric under 90-degree rotation and mirror (the grid's symmetries), within float noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <utility>

#include "image.h"
#include "render_core.h"
#include "test_util.h"
#include "volume.h"

namespace {

using namespace tgtest;
namespace pb = volmem::pb;

// Mean angle (degrees) between shading normals and analytic normals at random points, for an N^3 ML
// volume; also the same with the estimate's x and y components swapped (a plausible bug).
std::pair<double, double> normal_error(uint32_t N) {
  const auto src = volmem::open_volume("marschner-lobb:size=" + std::to_string(N));
  const std::vector<uint16_t> vol = volmem::materialise(*src);
  pb::TransferFunction tf;
  for (double v : {0.0, 1.0}) {
    auto* p = tf.add_points();
    p->set_value(v);
    p->set_alpha(0.5);
  }
  pb::SliceGeometry g;
  g.set_grid_width(1);
  g.set_grid_height(1);
  g.set_slice_count(1);
  g.set_slice_spacing(1);
  for (double x : {0.0, 0.0, -1.0}) g.add_view_dir(x);
  for (double x : {0.0, 0.0, 0.0}) g.add_eye(x);
  for (double x : {1.0, 0.0, 0.0}) g.add_u_axis(x);
  for (double x : {0.0, 1.0, 0.0}) g.add_v_axis(x);
  g.set_parallel_half_width(1);
  pb::VolumeRef vref;
  std::vector<volmem::render::RenderSetup> setups;
  for (int axis = 0; axis < 3; ++axis) {
    pb::ShadingParams sh;
    sh.set_ambient(0);
    sh.set_diffuse(1);
    sh.set_specular(0);
    sh.mutable_light_dir()->set_x(axis == 0);
    sh.mutable_light_dir()->set_y(axis == 1);
    sh.mutable_light_dir()->set_z(axis == 2);
    setups.push_back(volmem::render::RenderSetup::from_parts(tf, sh, pb::RendererSettings(), vref, g));
  }
  uint64_t seed = 7;
  auto uniform = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return double(seed >> 11) / double(uint64_t{1} << 53);
  };
  const double to_unit = 2.0 / (N - 1);  // index -> ML coordinate [-1,1]
  double sum_err = 0, sum_err_swapped = 0;
  int count = 0;
  while (count < 2000) {
    double idx[3];
    for (double& i : idx) i = 6 + uniform() * (N - 13);
    const double c[3] = {-1 + idx[0] * to_unit, -1 + idx[1] * to_unit, -1 + idx[2] * to_unit};
    if (c[0] * c[0] + c[1] * c[1] > 0.7) continue;  // the signal is defined for the inscribed cylinder
    double grad[3];
    for (int a = 0; a < 3; ++a) {
      double lo[3] = {c[0], c[1], c[2]}, hi[3] = {c[0], c[1], c[2]};
      lo[a] -= 1e-6;
      hi[a] += 1e-6;
      grad[a] = (volmem::marschner_lobb(hi[0], hi[1], hi[2]) - volmem::marschner_lobb(lo[0], lo[1], lo[2])) / 2e-6;
    }
    const double gn = std::sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]);
    if (gn < 1.0) continue;  // near-flat points have no meaningful normal
    int64_t p[3];
    uint16_t vox[8];
    for (int a = 0; a < 3; ++a) p[a] = int64_t(std::llround(idx[a] * 65536));
    for (int i = 0; i < 8; ++i) {
      const size_t x = size_t(p[0] >> 16) + (i & 1), y = size_t(p[1] >> 16) + ((i >> 1) & 1), z = size_t(p[2] >> 16) + ((i >> 2) & 1);
      vox[i] = vol[(z * N + y) * N + x];
    }
    double est[3];
    for (int a = 0; a < 3; ++a) {
      const auto s = volmem::render::shade_sample(setups[a], vox, p[0], p[1], p[2], 0, 0);
      EXPECT_GT(s.a, 0);
      est[a] = s.r / s.a;  // |n . axis|
    }
    double truth[3];
    for (int a = 0; a < 3; ++a) truth[a] = std::fabs(grad[a]) / gn;
    auto angle = [](const double a[3], const double b[3]) {
      const double d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) /
                       std::sqrt((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]));
      return std::acos(std::min(1.0, d)) * 180 / M_PI;
    };
    const double swapped[3] = {est[1], est[0], est[2]};
    sum_err += angle(est, truth);
    sum_err_swapped += angle(swapped, truth);
    ++count;
  }
  return {sum_err / count, sum_err_swapped / count};
}

// The gradient of the trilinear interpolant is, inside a cell, a forward difference blended over the
// other two axes: first-order accurate, so the normal error halves when the grid is refined twofold. A
// wrong gradient (wrong weights, swapped or mis-scaled axes, a sign slip) does not converge at all.
TEST(MarschnerLobb, ShadingNormalsFollowTheAnalyticGradient) {
  const auto [e64, s64] = normal_error(64);
  const auto [e128, s128] = normal_error(128);
  std::printf("mean normal error: 64^3 %.2f deg, 128^3 %.2f deg (swapped axes: %.1f, %.1f)\n", e64, e128, s64, s128);
  EXPECT_LT(e64, 12.0);
  EXPECT_LT(e128, 6.5);
  EXPECT_LT(e128, e64 / 1.6) << "normals do not converge like a correct trilinear gradient";
  EXPECT_GT(s128, 4 * e128) << "the check would not notice swapped gradient axes";
}

TEST(MarschnerLobb, ImageIsSymmetricAboutTheSignalAxis) {
  const auto dir = temp_dir("ml");
  const auto path = dir / "down_z.pbtxt";
  write_text(path, "frames: 1\nfly {\n"
                   "  keys { time: 0 camera { position { z: 6.5 } up { y: 1 } projection: PARALLEL parallel_height: 2.4 } }\n"
                   "  keys { time: 1 camera { position { z: 6.5 } up { y: 1 } projection: PARALLEL parallel_height: 2.4 } }\n"
                   "}\n");
  Scene sc(request("marschner-lobb:size=41", path.string(), 40, 40));
  const vt::RenderedFrame rf = sc.render(0, 2);
  const volmem::Image& im = rf.image;
  const uint32_t W = im.width;
  double worst = 0, energy = 0;
  for (uint32_t y = 0; y < W; ++y)
    for (uint32_t x = 0; x < W; ++x) {
      const float* a = im.pixel(x, y);
      const float* rot = im.pixel(W - 1 - y, x);     // 90 degree rotation
      const float* mir = im.pixel(W - 1 - x, y);     // mirror
      for (int ch = 0; ch < 4; ++ch) {
        worst = std::max({worst, double(std::fabs(a[ch] - rot[ch])), double(std::fabs(a[ch] - mir[ch]))});
        energy += a[ch];
      }
    }
  EXPECT_GT(energy / (W * W * 4), 0.05);
  EXPECT_LT(worst, 0.02) << "asymmetric rendering of a symmetric signal";
  std::filesystem::remove_all(dir);
}

}  // namespace
