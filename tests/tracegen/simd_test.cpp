// The batch shader's instruction-set paths (render_kernel.h): each path forced in turn must give the
// scalar shade_sample's bits on random neighbourhoods (flat, transparent and lit samples, shadows' incident
// light), and whole frames (image bytes and stream hashes) identical across paths and thread counts; the
// shading-free mode records the same streams. Paths the CPU lacks are reported as skipped.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "render_core.h"
#include "status.h"
#include "test_util.h"

namespace {

using namespace tgtest;
namespace pb = volmem::pb;
namespace vr = volmem::render;

const vr::SimdPath kPaths[] = {vr::SimdPath::kBaseline, vr::SimdPath::kAvx2, vr::SimdPath::kAvx512};

// Restores the path chosen at start-up when a test ends.
struct PathGuard {
  vr::SimdPath saved = vr::simd_path();
  ~PathGuard() { vr::set_simd_path(saved); }
};

pb::TransferFunction ramp() {
  pb::TransferFunction tf;
  const double pts[][5] = {{0, 0, 0, 0, 0}, {0.3, 0.9, 0.2, 0.1, 0}, {0.5, 0.4, 0.8, 0.3, 0.6}, {1, 1, 1, 1, 1}};
  for (const auto& q : pts) {
    pb::TransferPoint* p = tf.add_points();
    p->set_value(q[0]);
    p->set_r(q[1]);
    p->set_g(q[2]);
    p->set_b(q[3]);
    p->set_alpha(q[4]);
  }
  return tf;
}

pb::SliceGeometry geometry(bool perspective) {
  pb::SliceGeometry g;
  g.set_grid_width(64);
  g.set_grid_height(8);
  g.set_supersample(1);
  g.set_slice_count(4);
  g.set_slice_spacing(0.8);
  g.set_perspective(perspective);
  g.set_tan_half_fov(0.4);
  g.set_parallel_half_width(30);
  for (double v : {0.2, -0.3, 0.93}) g.add_view_dir(v);
  for (double v : {0.0, 0.0, -80.0}) g.add_eye(v);
  for (double v : {1.0, 0.0, 0.0}) g.add_u_axis(v);
  for (double v : {0.0, 1.0, 0.0}) g.add_v_axis(v);
  return g;
}

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

TEST(Simd, EveryPathMatchesShadeSampleBitForBit) {
  PathGuard guard;
  std::mt19937 rng(7);
  for (bool perspective : {false, true}) {
    pb::RendererSettings rs;
    rs.set_shadows(true);
    pb::VolumeRef vref;
    vref.set_spacing_x(1);
    vref.set_spacing_y(1.5);
    vref.set_spacing_z(0.7);
    const vr::RenderSetup setup = vr::RenderSetup::from_parts(ramp(), pb::ShadingParams(), rs, vref, geometry(perspective));
    vr::SampleBatch in;
    struct Ref { uint16_t vox[8]; int64_t x, y, z; uint32_t c; float incident; };
    std::vector<Ref> refs(vr::kBatch);
    for (uint32_t i = 0; i < vr::kBatch; ++i) {
      Ref& r = refs[i];
      const int kind = int(i % 4);  // 0: random, 1: flat, 2: transparent (low values), 3: nearly flat
      const uint16_t base = uint16_t(rng() % 65536);
      for (int j = 0; j < 8; ++j)
        r.vox[j] = kind == 1 ? base : kind == 2 ? uint16_t(rng() % 1000) : kind == 3 ? uint16_t(base | (rng() & 1)) : uint16_t(rng() % 65536);
      r.x = int64_t(rng() % (40u << 16)), r.y = int64_t(rng() % (40u << 16)), r.z = int64_t(rng() % (40u << 16));
      r.c = i % 64;
      r.incident = float(rng() % 1000) / 999.f;
      for (int j = 0; j < 8; ++j) in.vox[j][i] = r.vox[j];
      in.fx[i] = float(r.x & 0xffff) * (1.f / 65536.f);
      in.fy[i] = float(r.y & 0xffff) * (1.f / 65536.f);
      in.fz[i] = float(r.z & 0xffff) * (1.f / 65536.f);
      in.len[i] = setup.path_length(r.c, 3);
      in.incident[i] = r.incident;
      in.col[i] = r.c;
    }
    in.n = vr::kBatch;
    int tested = 0;
    for (vr::SimdPath p : kPaths) {
      if (!vr::simd_path_supported(p)) continue;
      vr::set_simd_path(p);
      ++tested;
      vr::KernelParams kp{};
      kp.sigma = setup.lut.sigma.data();
      kp.entries = setup.lut.entries.data();
      kp.alpha_fixed = setup.alpha_fixed.empty() ? nullptr : setup.alpha_fixed.data();
      kp.ambient = setup.ambient, kp.diffuse = setup.diffuse, kp.specular = setup.specular, kp.shininess = setup.shininess;
      for (int a = 0; a < 3; ++a) kp.light[a] = setup.light[a], kp.half[a] = setup.half[a], kp.grad_scale[a] = setup.grad_scale[a];
      kp.threshold2 = setup.gradient_threshold * setup.gradient_threshold;
      vr::BatchOut out;
      (p == vr::SimdPath::kAvx512 ? vr::kernel_avx512::shade : p == vr::SimdPath::kAvx2 ? vr::kernel_avx2::shade : vr::kernel_baseline::shade)(kp, in, out);
      int transparent = 0, lit = 0;
      for (uint32_t i = 0; i < vr::kBatch; ++i) {
        const Ref& r = refs[i];
        const vr::Rgba s = vr::shade_sample(setup, r.vox, r.x, r.y, r.z, r.c, 3, r.incident);
        transparent += s.a == 0.f;
        lit += s.a > 0.f;
        ASSERT_EQ(bits(out.r[i]), bits(s.r)) << vr::simd_path_name(p) << " sample " << i;
        ASSERT_EQ(bits(out.g[i]), bits(s.g)) << vr::simd_path_name(p) << " sample " << i;
        ASSERT_EQ(bits(out.b[i]), bits(s.b)) << vr::simd_path_name(p) << " sample " << i;
        ASSERT_EQ(bits(out.a[i]), bits(s.a)) << vr::simd_path_name(p) << " sample " << i;
      }
      EXPECT_GT(transparent, 10);
      EXPECT_GT(lit, 100);
    }
    EXPECT_GE(tested, 1);
  }
}

// Whole frames: perspective with shadows and an oblique light, parallel with early termination; every
// path and 1 or 2 threads give the same image bytes and stream hashes.
TEST(Simd, FramesIdenticalAcrossPathsAndThreads) {
  PathGuard guard;
  struct Setup { const char* path; bool shadows, early; };
  for (const Setup& cs : {Setup{"orbit:frames=2,elevation=25", true, false}, Setup{"orbit-parallel", false, true}}) {
    vt::RecordRequest r = request("shepp-logan:size=40", cs.path, 48, 40);
    r.shadows = cs.shadows;
    r.early_termination = cs.early;
    Scene sc(r);
    std::string ref_image;
    uint64_t ref_voxel = 0, ref_sub = 0;
    int runs = 0;
    for (vr::SimdPath p : kPaths) {
      if (!vr::simd_path_supported(p)) {
        std::printf("SIMD path %s not supported by this CPU: not compared\n", vr::simd_path_name(p));
        continue;
      }
      vr::set_simd_path(p);
      for (uint32_t threads : {1u, 2u}) {
        vt::RenderedFrame rf = sc.render(1, threads);
        vt::fill_hashes(&rf.trace);
        const std::string image(reinterpret_cast<const char*>(rf.image.rgba.data()), rf.image.rgba.size() * sizeof(float));
        ASSERT_FALSE(image.empty());
        if (runs++ == 0) {
          ref_image = image;
          ref_voxel = rf.trace.info.voxel_hash();
          ref_sub = rf.trace.info.subcube_hash();
          continue;
        }
        EXPECT_EQ(image, ref_image) << cs.path << ": " << vr::simd_path_name(p) << ", " << threads << " threads";
        EXPECT_EQ(rf.trace.info.voxel_hash(), ref_voxel) << vr::simd_path_name(p) << ", " << threads << " threads";
        EXPECT_EQ(rf.trace.info.subcube_hash(), ref_sub) << vr::simd_path_name(p) << ", " << threads << " threads";
      }
    }
    EXPECT_GE(runs, 2);
  }
}

TEST(Simd, ForcedPathTheCpuLacksIsAnError) {
  PathGuard guard;
  for (vr::SimdPath p : kPaths) {
    if (!vr::simd_path_supported(p)) {
      EXPECT_THROW(vr::set_simd_path(p), volmem::Error);
    }
  }
  EXPECT_NO_THROW(vr::set_simd_path(vr::SimdPath::kBaseline));
}

// No image wanted: nothing is shaded, the streams are the same; early termination still shades.
TEST(NoShading, SameStreamsNoImage) {
  for (bool early : {false, true}) {
    vt::RecordRequest r = request("shepp-logan:size=40", "orbit:frames=2,elevation=25", 48, 40);
    r.early_termination = early;
    Scene sc(r);
    vt::RenderedFrame full = sc.render(1, 2);
    vt::RenderOptions o;
    o.threads = 2;
    o.shade = false;
    vt::RenderedFrame bare = sc.renderer->render(1, sc.cameras[1], o);
    vt::fill_hashes(&full.trace);
    vt::fill_hashes(&bare.trace);
    EXPECT_EQ(bare.trace.info.voxel_hash(), full.trace.info.voxel_hash());
    EXPECT_EQ(bare.trace.info.subcube_hash(), full.trace.info.subcube_hash());
    EXPECT_EQ(bare.trace.info.sample_count(), full.trace.info.sample_count());
    EXPECT_EQ(bare.image.rgba.empty(), !early) << "early termination needs the opacities, so it shades";
  }
}

}  // namespace
