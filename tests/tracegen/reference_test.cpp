// The renderer against an independent, plainly written ray caster: per grid pixel, a ray sampled at the
// slice depths with double-precision positions, trilinear interpolation written as a weighted sum of the
// eight corners, the gradient as the sum of the corners' weight derivatives, the transfer function
// evaluated from its points (no lookup table), opacity correction with pow(), Phong in double.
//
// PSNR bound (45 dB) and why: the two differ only in (a) fixed-point positions: p0 and step are rounded
// to 2^-16 voxel, so a sample is off by at most 2^-17 (1 + c) voxel, c <= grid width (here < 200), i.e.
// < 0.002 voxel; (b) the lookup table rounds the interpolated value to the nearest of 65536 entries
// (< 0.5/65535 in value); (c) float instead of double arithmetic (~1e-7 relative). With the presets'
// steepest opacity ramp (marschner-lobb: 0.8 over 0.04 in value) and the signals' value gradients
// (< 0.1 per voxel at these sizes), (a) moves opacities by < 0.8/0.04 * 0.1 * 0.002 = 0.004 at worst and
// typically far less; averaged over the image that is far above 45 dB (an RMS error of 0.0056). A
// half-voxel shift of the positions (a real bug) drops the PSNR well below the bound, which the test checks
// too, so the bound is tight enough to catch interpolation or geometry errors.
#include <gtest/gtest.h>

#include <cmath>

#include "image.h"
#include "test_util.h"
#include "volume.h"

namespace {

using namespace tgtest;
using volmem::Image;

double tf_channel(const volmem::pb::TransferFunction& tf, double t, int ch) {
  auto get = [&](const volmem::pb::TransferPoint& p) {
    return ch == 0 ? p.r() : ch == 1 ? p.g() : ch == 2 ? p.b() : p.alpha();
  };
  const int n = tf.points_size();
  if (t <= tf.points(0).value()) return get(tf.points(0));
  for (int k = 0; k + 1 < n; ++k) {
    const auto &a = tf.points(k), &b = tf.points(k + 1);
    if (t <= b.value()) {
      const double w = b.value() > a.value() ? (t - a.value()) / (b.value() - a.value()) : 1;
      return get(a) + w * (get(b) - get(a));
    }
  }
  return get(tf.points(n - 1));
}

// The independent ray caster. shift_x offsets every sample position (index units) to prove sensitivity.
Image reference_render(const Scene& sc, const vt::RenderedFrame& rf, double shift_x = 0) {
  const vt::FrameGeometry& g = rf.geometry;
  const std::vector<uint16_t> vol = volmem::materialise(*sc.source);
  const uint32_t* dim = g.dims;
  auto at = [&](int64_t x, int64_t y, int64_t z) -> double {
    return vol[(size_t(z) * dim[1] + size_t(y)) * dim[0] + size_t(x)];
  };
  const auto& tf = sc.header.transfer();
  const auto& sh = sc.header.shading();
  double light[3], half[3];
  for (int i = 0; i < 3; ++i) light[i] = -g.dir[i];
  for (int i = 0; i < 3; ++i) half[i] = light[i];  // headlight: light and viewer coincide
  std::vector<double> grid(size_t(g.grid_w) * g.grid_h * 4, 0.0);
  for (uint32_t v = 0; v < g.grid_h; ++v) {
    for (uint32_t c = 0; c < g.grid_w; ++c) {
      double x, y;
      if (g.perspective) {
        x = ((2.0 * c + 1) / g.grid_w - 1) * g.tan_x;
        y = (1 - (2.0 * v + 1) / g.grid_h) * g.tan_y;
      } else {
        x = ((2.0 * c + 1) / g.grid_w - 1) * g.half_w;
        y = (1 - (2.0 * v + 1) / g.grid_h) * g.half_h;
      }
      double C[3] = {0, 0, 0}, A = 0;
      for (uint32_t s = 0; s < g.slices; ++s) {
        const double d = g.first_depth + s * g.spacing;
        double idx[3];
        for (int i = 0; i < 3; ++i) {
          const double w = g.perspective ? g.eye[i] + d * (g.dir[i] + x * g.u[i] + y * g.v[i])
                                         : g.eye[i] + d * g.dir[i] + x * g.u[i] + y * g.v[i];
          idx[i] = w / g.rel[i];
        }
        idx[0] += shift_x;
        bool inside = true;
        for (int i = 0; i < 3; ++i) inside = inside && idx[i] >= 0 && idx[i] < dim[i] - 1.0;
        if (!inside) continue;
        const int64_t b[3] = {int64_t(std::floor(idx[0])), int64_t(std::floor(idx[1])), int64_t(std::floor(idx[2]))};
        const double f[3] = {idx[0] - b[0], idx[1] - b[1], idx[2] - b[2]};
        double val = 0, grad[3] = {0, 0, 0};
        for (int corner = 0; corner < 8; ++corner) {
          const int o[3] = {corner & 1, (corner >> 1) & 1, (corner >> 2) & 1};
          double w[3], dw[3];
          for (int i = 0; i < 3; ++i) {
            w[i] = o[i] ? f[i] : 1 - f[i];
            dw[i] = o[i] ? 1 : -1;
          }
          const double vc = at(b[0] + o[0], b[1] + o[1], b[2] + o[2]);
          val += vc * w[0] * w[1] * w[2];
          grad[0] += vc * dw[0] * w[1] * w[2];
          grad[1] += vc * w[0] * dw[1] * w[2];
          grad[2] += vc * w[0] * w[1] * dw[2];
        }
        const double t = val / 65535.0;
        const double alpha = tf_channel(tf, t, 3);
        if (alpha <= 0) continue;
        const double len = g.perspective ? g.spacing * std::sqrt(1 + x * x + y * y) : g.spacing;
        const double a = 1 - std::pow(1 - std::min(alpha, 1 - 1e-13), len);
        for (int i = 0; i < 3; ++i) grad[i] /= 65535.0 * g.rel[i];
        const double gn = std::sqrt(grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2]);
        double diffuse = sh.diffuse(), spec = 0;
        if (gn > sh.gradient_threshold()) {
          const double ndl = std::fabs((grad[0] * light[0] + grad[1] * light[1] + grad[2] * light[2]) / gn);
          const double ndh = std::fabs((grad[0] * half[0] + grad[1] * half[1] + grad[2] * half[2]) / gn);
          diffuse = sh.diffuse() * ndl;
          spec = sh.specular() * std::pow(ndh, sh.shininess());
        }
        for (int ch = 0; ch < 3; ++ch) {
          const double col = std::min(tf_channel(tf, t, ch) * (sh.ambient() + diffuse) + spec, 1.0) * a;
          C[ch] += (1 - A) * col;
        }
        A += (1 - A) * a;
      }
      double* out = &grid[(size_t(v) * g.grid_w + c) * 4];
      out[0] = C[0], out[1] = C[1], out[2] = C[2], out[3] = A;
    }
  }
  Image img = volmem::make_image(g.grid_w / g.k, g.grid_h / g.k);
  for (uint32_t y = 0; y < img.height; ++y)
    for (uint32_t x = 0; x < img.width; ++x)
      for (int ch = 0; ch < 4; ++ch) {
        double sum = 0;
        for (uint32_t j = 0; j < g.k; ++j)
          for (uint32_t i = 0; i < g.k; ++i) sum += grid[((size_t(y) * g.k + j) * g.grid_w + x * g.k + i) * 4 + ch];
        img.pixel(x, y)[ch] = float(sum / (g.k * g.k));
      }
  return img;
}

constexpr double kPsnrBound = 45.0;

void expect_agreement(const vt::RecordRequest& req, uint32_t frame) {
  Scene sc(req);
  const vt::RenderedFrame rf = sc.render(frame);
  ASSERT_GT(rf.trace.info.sample_count(), 1000u);
  const Image ref = reference_render(sc, rf);
  const volmem::ImageDiff d = volmem::compare_images(ref, rf.image);
  double energy = 0;
  for (float x : ref.rgba) energy += x;
  EXPECT_GT(energy / ref.rgba.size(), 0.01) << "reference image is nearly empty: the comparison would be vacuous";
  EXPECT_GE(d.psnr_db, kPsnrBound) << req.volume_spec << " " << req.path_spec << " max error " << d.max_abs_error;
  // Sensitivity: half a voxel off is a real bug and must fail the bound.
  const Image shifted = reference_render(sc, rf, 0.5);
  EXPECT_LT(volmem::compare_images(shifted, rf.image).psnr_db, kPsnrBound);
}

TEST(ReferenceRayCaster, MarschnerLobbPerspectiveOrbit) {
  expect_agreement(request("marschner-lobb:size=32", "orbit:frames=3,elevation=25", 40, 40), 1);
}

TEST(ReferenceRayCaster, SpheresParallel) {
  expect_agreement(request("spheres:size=40", "orbit:frames=4,elevation=10,parallel=1", 48, 48), 1);
}

TEST(ReferenceRayCaster, SheppLoganInsideTheVolume) {
  // The walk-through's frame 10 has the eye inside the volume: near-plane and frustum clipping.
  expect_agreement(request("shepp-logan:size=40", "walkthrough", 48, 36), 10);
}

TEST(ReferenceRayCaster, NonCubicVolumeWithSupersampling) {
  // A small image forces supersampling (k > 1): the box filter must match too.
  vt::RecordRequest r = request("marschner-lobb:dims=36x28x20", "orbit:frames=2,elevation=30,fov=40", 16, 16);
  Scene probe(r);
  EXPECT_GT(probe.render(0).geometry.k, 1u);
  expect_agreement(r, 0);
}

}  // namespace
