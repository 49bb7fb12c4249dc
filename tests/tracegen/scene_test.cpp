// Camera paths, transfer functions, geometry: parsing, errors, interpolation, default framing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "geometry.h"
#include "render_core.h"
#include "status.h"
#include "test_util.h"
#include "text_config.h"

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

TEST(CameraPath, InlineOrbitKeys) {
  const pb::CameraPath p = vt::load_camera_path("orbit:frames=12,elevation=30,radius=5,fov=40,parallel=1,start=10,sweep=90,height=3");
  EXPECT_EQ(p.frames(), 12u);
  EXPECT_DOUBLE_EQ(p.orbit().elevation_deg(), 30);
  EXPECT_DOUBLE_EQ(p.orbit().radius(), 5);
  EXPECT_DOUBLE_EQ(p.orbit().fov_deg(), 40);
  EXPECT_EQ(p.orbit().projection(), pb::Camera::PARALLEL);
  EXPECT_DOUBLE_EQ(p.orbit().parallel_height(), 3);
  const auto cams = vt::resolve_cameras(p, "x");
  ASSERT_EQ(cams.size(), 12u);
  // frame 0 at azimuth 10, elevation 30, radius 5
  const double el = 30 * M_PI / 180, az = 10 * M_PI / 180;
  EXPECT_NEAR(cams[0].position().x(), 5 * std::cos(el) * std::sin(az), 1e-12);
  EXPECT_NEAR(cams[0].position().y(), 5 * std::sin(el), 1e-12);
  // last frame at 10 + 90*11/12
  const double az_last = (10 + 90.0 * 11 / 12) * M_PI / 180;
  EXPECT_NEAR(cams[11].position().z(), 5 * std::cos(el) * std::cos(az_last), 1e-12);
}

TEST(CameraPath, InlineErrorsListValidKeys) {
  const std::string e = error_of([] { vt::load_camera_path("orbit:frames=4,elevaton=20"); });
  EXPECT_NE(e.find("elevaton"), std::string::npos) << e;
  EXPECT_NE(e.find("valid keys: frames, framing, elevation"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean elevation?"), std::string::npos) << e;
  EXPECT_NE(error_of([] { vt::load_camera_path("orbit:frames=0"); }).find("frames"), std::string::npos);
  EXPECT_NE(error_of([] { vt::load_camera_path("orbit:fov=abc"); }).find("not a number"), std::string::npos);
  EXPECT_NE(error_of([] { vt::load_camera_path("orbit:elevation=90"); }).find("elevation"), std::string::npos);
  EXPECT_NE(error_of([] { vt::load_camera_path("nosuchpath"); }).find("orbit-parallel"), std::string::npos);
}

TEST(CameraPath, FileErrorsNameFileLineAndField) {
  const auto dir = temp_dir("paths");
  const auto bad = dir / "bad.pbtxt";
  write_text(bad, "frames: 4\norbit {\n  radius: 3\n  elevaton: 20\n}\n");
  const std::string e = error_of([&] { vt::load_camera_path(bad.string()); });
  EXPECT_NE(e.find(bad.string()), std::string::npos) << e;
  EXPECT_NE(e.find("line 4"), std::string::npos) << e;
  EXPECT_NE(e.find("elevaton"), std::string::npos) << e;
  const auto one_key = dir / "one.pbtxt";
  write_text(one_key, "frames: 4\nfly { keys { time: 0 camera { position { z: 3 } } } }\n");
  const std::string e2 = error_of([&] { vt::load_camera_path(one_key.string()); });
  EXPECT_NE(e2.find("fly.keys"), std::string::npos) << e2;
  const auto unsorted = dir / "unsorted.pbtxt";
  write_text(unsorted, "fly { keys { time: 1 camera { position { z: 3 } } } keys { time: 0 camera { position { z: 2 } } } }\n");
  EXPECT_NE(error_of([&] { vt::load_camera_path(unsorted.string()); }).find("fly.keys[1].time"), std::string::npos);
  const auto no_pos = dir / "nopos.pbtxt";
  write_text(no_pos, "fly { keys { time: 0 camera { position { z: 3 } } } keys { time: 1 camera { fov_deg: 20 } } }\n");
  EXPECT_NE(error_of([&] { vt::load_camera_path(no_pos.string()); }).find("fly.keys[1].camera.position"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(CameraPath, ShippedPathsLoadAndFlyThroughHitsKeyframes) {
  // every file in configs/paths is embedded and loads (the list comes from the directory, so a new
  // shipped path is covered without touching this test)
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(std::string(VOLMEM_SOURCE_DIR) + "/configs/paths"))
    if (e.path().extension() == ".pbtxt") files.push_back(e.path().stem().string());
  std::sort(files.begin(), files.end());
  std::vector<std::string> embedded = vt::embedded_config_names("paths");
  std::sort(embedded.begin(), embedded.end());
  EXPECT_EQ(files, embedded);
  for (const std::string must : {"orbit", "orbit-parallel", "flythrough", "walkthrough", "brain-front", "paper", "paper-views"})
    EXPECT_NE(std::find(files.begin(), files.end(), must), files.end()) << must;
  for (const std::string& name : files) {
    const pb::CameraPath p = vt::load_camera_path(name);
    EXPECT_EQ(vt::resolve_cameras(p, name).size(), p.frames()) << name;
    // the shipped file and the embedded copy are the same config
    pb::CameraPath from_file;
    volmem::read_text_config(std::string(VOLMEM_SOURCE_DIR) + "/configs/paths/" + name + ".pbtxt", &from_file);
    EXPECT_EQ(from_file.SerializeAsString(), p.SerializeAsString()) << name;
  }
  // 4 keys at t = 0..3 and 7 frames: frame 2k sits exactly on key k; position, look-at, fov interpolated.
  pb::CameraPath p = vt::load_camera_path("flythrough");
  p.set_frames(7);
  const auto cams = vt::resolve_cameras(p, "flythrough");
  for (int k = 0; k < 4; ++k) {
    const pb::Camera& key = p.fly().keys(k).camera();
    EXPECT_NEAR(cams[2 * k].position().x(), key.position().x(), 1e-12);
    EXPECT_NEAR(cams[2 * k].position().y(), key.position().y(), 1e-12);
    EXPECT_NEAR(cams[2 * k].look_at().y(), key.look_at().y(), 1e-12);
    EXPECT_NEAR(cams[2 * k].fov_deg(), key.fov_deg(), 1e-12);
  }
  // between keys the spline is smooth: the midpoint is not the chord midpoint of a curved path
  const auto& k1 = p.fly().keys(1).camera().position();
  const auto& k2 = p.fly().keys(2).camera().position();
  EXPECT_GT(std::fabs(cams[3].position().y() - (k1.y() + k2.y()) / 2), 1e-3);
}

// The default orbit (and the shipped one) keeps the eight corners of the volume inside the image.
TEST(Geometry, DefaultOrbitShowsTheWholeVolume) {
  for (const std::string spec : {"orbit", "orbit:frames=24", "orbit-parallel"}) {
    const pb::CameraPath p = vt::load_camera_path(spec);
    for (const std::string vol : {"spheres:size=64", "spheres:dims=64x40x30"}) {
      const auto src = volmem::open_volume(vol);
      pb::RendererSettings rs;
      rs.set_image_width(64);
      rs.set_image_height(64);
      for (const pb::Camera& cam : vt::resolve_cameras(p, spec)) {
        const vt::FrameGeometry g = vt::compute_geometry(src->info(), cam, rs);
        for (int corner = 0; corner < 8; ++corner) {
          double rel[3];
          for (int a = 0; a < 3; ++a) rel[a] = ((corner >> a) & 1 ? (g.dims[a] - 1.0) : 0.0) * g.rel[a] - g.eye[a];
          const double d = rel[0] * g.dir[0] + rel[1] * g.dir[1] + rel[2] * g.dir[2];
          const double u = rel[0] * g.u[0] + rel[1] * g.u[1] + rel[2] * g.u[2];
          const double v = rel[0] * g.v[0] + rel[1] * g.v[1] + rel[2] * g.v[2];
          ASSERT_GT(d, 0);
          if (g.perspective) {
            EXPECT_LE(std::fabs(u / d), g.tan_x) << spec << " " << vol;
            EXPECT_LE(std::fabs(v / d), g.tan_y) << spec << " " << vol;
          } else {
            EXPECT_LE(std::fabs(u), g.half_w) << spec << " " << vol;
            EXPECT_LE(std::fabs(v), g.half_h) << spec << " " << vol;
          }
        }
      }
    }
  }
}

// The anti-aliasing rule: the supersample factor is the smallest k with rear spacing <= the bound.
TEST(Geometry, SupersampleIsSmallestSatisfyingTheRearSpacingRule) {
  const auto src = volmem::open_volume("spheres:size=100");
  const pb::CameraPath p = vt::load_camera_path("orbit:frames=1");
  const pb::Camera cam = vt::resolve_cameras(p, "o")[0];
  for (uint32_t w : {16u, 50u, 100u, 400u}) {
    pb::RendererSettings rs;
    rs.set_image_width(w);
    rs.set_image_height(w);
    const vt::FrameGeometry g = vt::compute_geometry(src->info(), cam, rs);
    EXPECT_LE(g.slice.rear_sample_spacing(), 1.0 + 1e-9) << w;
    if (g.k > 1) {
      EXPECT_GT(g.slice.rear_sample_spacing() * g.k / (g.k - 1), 1.0) << w << ": k - 1 would do";
    }
    EXPECT_EQ(g.grid_w, w * g.k);
    // rearmost slice still intersects or bounds the volume; first slice is in front of the eye
    EXPECT_GT(g.first_depth, 0);
    EXPECT_GT(g.slices, 100u);
  }
}

TEST(Geometry, ActiveColumnsSolvedExactly) {
  const uint32_t dims[3] = {10, 7, 5};
  uint64_t seed = 12345;
  auto rnd = [&](int64_t lo, int64_t hi) {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return lo + int64_t((seed >> 33) % uint64_t(hi - lo + 1));
  };
  for (int trial = 0; trial < 3000; ++trial) {
    int64_t p0[3], step[3];
    for (int a = 0; a < 3; ++a) {
      p0[a] = rnd(-20 << 16, 20 << 16);
      step[a] = trial % 7 == 0 ? 0 : rnd(-(1 << 16), 1 << 16);
    }
    const uint32_t width = uint32_t(rnd(1, 80));
    uint32_t lo, hi;
    const bool any = vt::active_columns(p0, step, dims, width, &lo, &hi);
    for (uint32_t c = 0; c < width; ++c) {
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        const int64_t p = p0[a] + int64_t(c) * step[a];
        inside = inside && p >= 0 && p < (int64_t(dims[a]) - 1) << 16;
      }
      ASSERT_EQ(inside, any && c >= lo && c < hi) << "trial " << trial << " column " << c;
    }
  }
}

TEST(TransferFunction, PresetsLoadAndTabulate) {
  for (const std::string name : {"ct-bone", "mri-head", "marschner-lobb", "shepp-logan", "spheres"}) {
    const pb::TransferFunction tf = vt::load_transfer(name);
    const volmem::render::TransferLut lut = volmem::render::TransferLut::build(tf);
    ASSERT_EQ(lut.entries.size(), 65536u * 4);
    // the table follows the points: at each point's value the colour and opacity are the point's
    for (const pb::TransferPoint& p : tf.points()) {
      const size_t i = size_t(std::lround(p.value() * 65535));
      EXPECT_NEAR(lut.entries[i * 4 + 0], p.r(), 1e-3) << name;
      EXPECT_NEAR(1 - std::exp(-lut.entries[i * 4 + 3]), p.alpha(), 1e-3) << name;
    }
    EXPECT_TRUE(lut.transparent_range(0, 0)) << name << ": value 0 (empty space) must be transparent";
    EXPECT_FALSE(lut.transparent_range(0, 65535)) << name;
  }
  EXPECT_EQ(vt::default_transfer_name(volmem::open_volume("marschner-lobb:size=8")->info()), "marschner-lobb");
  EXPECT_EQ(vt::default_transfer_name(volmem::open_volume("spheres:size=8")->info()), "spheres");
}

TEST(TransferFunction, ErrorsNameFileAndField) {
  const auto dir = temp_dir("tf");
  const auto f = dir / "tf.pbtxt";
  write_text(f, "points { value: 0 alpha: 0 }\npoints { value: 0.5 alpha: 1.5 }\n");
  std::string e = error_of([&] { vt::load_transfer(f.string()); });
  EXPECT_NE(e.find("points[1].alpha"), std::string::npos) << e;
  write_text(f, "points { value: 0.6 }\npoints { value: 0.5 }\n");
  EXPECT_NE(error_of([&] { vt::load_transfer(f.string()); }).find("sorted"), std::string::npos);
  write_text(f, "points { value: 0.6 }\n");
  EXPECT_NE(error_of([&] { vt::load_transfer(f.string()); }).find("at least two"), std::string::npos);
  write_text(f, "points { value: 0.1 }\npoints { valeu: 0.5 }\n");
  e = error_of([&] { vt::load_transfer(f.string()); });
  EXPECT_NE(e.find("line 2"), std::string::npos) << e;
  EXPECT_NE(error_of([] { vt::load_transfer("nosuchpreset"); }).find("ct-bone"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Shading degenerate cases: a flat neighbourhood (zero gradient) gives finite colour, no NaN.
TEST(Shading, ZeroGradientIsFinite) {
  pb::TransferFunction tf;
  auto* a = tf.add_points();
  a->set_value(0);
  a->set_alpha(0.5);
  auto* b = tf.add_points();
  b->set_value(1);
  b->set_alpha(0.5);
  pb::SliceGeometry g;
  g.set_grid_width(2);
  g.set_grid_height(2);
  g.set_slice_count(1);
  g.set_slice_spacing(1);
  for (double x : {0.0, 0.0, 1.0}) g.add_view_dir(x);
  for (double x : {0.0, 0.0, 0.0}) g.add_eye(x);
  for (double x : {1.0, 0.0, 0.0}) g.add_u_axis(x);
  for (double x : {0.0, 1.0, 0.0}) g.add_v_axis(x);
  g.set_parallel_half_width(1);
  const auto setup = volmem::render::RenderSetup::from_parts(tf, pb::ShadingParams(), pb::RendererSettings(), pb::VolumeRef(), g);
  const uint16_t flat[8] = {30000, 30000, 30000, 30000, 30000, 30000, 30000, 30000};
  const auto s = volmem::render::shade_sample(setup, flat, 1234, 5678, 999, 0, 0);
  EXPECT_TRUE(std::isfinite(s.r) && std::isfinite(s.a));
  EXPECT_NEAR(s.a, 0.5, 1e-4);
  EXPECT_NEAR(s.r, 0.5 * (0.2 + 0.7), 1e-4);  // ambient + diffuse, no highlight
}

}  // namespace
