// Shading extremes (issue 7 item 3): opacity 0 everywhere (nothing composited, early termination never
// fires), opacity 1 everywhere (termination after exactly one sample per ray that enters the volume),
// constant volumes (zero gradient), and float32 volumes with huge, tiny, denormal and non-finite values
// written as .raw and .nrrd files: the image never holds NaN or Inf, and replay at data fidelity
// reproduces it bit for bit from the voxels its modelled memory returned.
#include <cfloat>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>

#include "extremes_util.h"
#include "replay.h"
#include "volume_write.h"

namespace extremes {
namespace {

std::string flat_transfer(const TempDir& dir, const std::string& name, double alpha) {
  std::ostringstream s;
  s << "name: \"" << name << "\"\n"
    << "points { value: 0 r: 0.9 g: 0.6 b: 0.3 alpha: " << alpha << " }\n"
    << "points { value: 1 r: 0.2 g: 0.5 b: 1.0 alpha: " << alpha << " }\n";
  return dir.write(name + ".pbtxt", s.str());
}

vt::RecordRequest shaded_request(const std::string& volume, const std::string& transfer, bool early,
                                 double term_alpha = 0.98) {
  vt::RecordRequest r = request(volume, 20, 16);
  r.transfer_spec = transfer;
  r.early_termination = early;
  r.termination_alpha = term_alpha;
  return r;
}

const pb::Camera kView = camera(1.2, 0.7, 2.6);

TEST(Opacity, ZeroEverywhereCompositesNothingAndNeverTerminates) {
  TempDir dir;
  const std::string tf = flat_transfer(dir, "clear", 0);
  Scene early(shaded_request("marschner-lobb:size=16", tf, true));
  Scene full(shaded_request("marschner-lobb:size=16", tf, false));
  const vt::RenderedFrame a = early.render(kView), b = full.render(kView);
  // Termination never fires: every grid point inside the volume is sampled (complete check).
  const FrameCheck fc = check_frame(early, a, /*complete=*/true);
  EXPECT_GT(fc.samples, 0u);
  EXPECT_EQ(a.trace.info.sample_count(), b.trace.info.sample_count());
  EXPECT_EQ(a.trace.info.voxel_hash(), b.trace.info.voxel_hash());
  for (float f : a.image.rgba) ASSERT_EQ(f, 0.f) << "a transparent volume composited something";
  // Space leaping with nothing visible skips every sample; the image is still exactly empty.
  vt::RecordRequest leap_req = shaded_request("marschner-lobb:size=16", tf, true);
  leap_req.space_leaping = true;
  Scene leap(leap_req);
  const vt::RenderedFrame c = leap.render(kView);
  EXPECT_EQ(c.trace.info.sample_count(), 0u);
  for (float f : c.image.rgba) ASSERT_EQ(f, 0.f);
}

// Grid pixels (c, v) a frame's samples fall on, with the slice of their first sample.
std::map<std::pair<uint32_t, uint32_t>, uint32_t> first_slice_per_pixel(const volmem::FrameTrace& t, uint64_t* samples) {
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> first;
  *samples = 0;
  for (const volmem::RowRecord& r : t.rows)
    volmem::for_each_sample(t, r, [&](uint32_t c, int64_t, int64_t, int64_t) {
      first.emplace(std::make_pair(c, r.v), r.slice);
      ++*samples;
    });
  return first;
}

class OpacityOne : public ::testing::TestWithParam<double> {};
TEST_P(OpacityOne, TerminatesAfterExactlyOneSamplePerRay) {
  TempDir dir;
  const std::string tf = flat_transfer(dir, "opaque", 1);
  Scene early(shaded_request("marschner-lobb:size=16", tf, true, GetParam()));
  Scene full(shaded_request("marschner-lobb:size=16", tf, false));
  const vt::RenderedFrame a = early.render(kView), b = full.render(kView);
  check_frame(early, a, /*complete=*/false);
  uint64_t sa = 0, sb = 0;
  const auto pa = first_slice_per_pixel(a.trace, &sa), pb_ = first_slice_per_pixel(b.trace, &sb);
  EXPECT_EQ(sa, pa.size()) << "some ray took more than one sample";
  EXPECT_EQ(pa, pb_) << "the one sample must be the ray's first, on every ray that enters the volume";
  EXPECT_LT(sa, sb);
  EXPECT_TRUE(image_finite(a.image));
  // Opaque from the first sample: each image pixel's alpha is the share of its supersample cells hit.
  const uint32_t k = a.trace.info.geometry().supersample();
  for (uint32_t y = 0; y < a.image.height; ++y)
    for (uint32_t x = 0; x < a.image.width; ++x) {
      uint32_t hit = 0;
      for (uint32_t dy = 0; dy < k; ++dy)
        for (uint32_t dx = 0; dx < k; ++dx) hit += pa.count({x * k + dx, y * k + dy});
      EXPECT_NEAR(a.image.pixel(x, y)[3], double(hit) / (k * k), 1e-5) << x << "," << y;
    }
  // The same image as the full render: samples behind an opaque one contribute nothing.
  for (size_t i = 0; i < a.image.rgba.size(); ++i) ASSERT_NEAR(a.image.rgba[i], b.image.rgba[i], 1e-6);
}
INSTANTIATE_TEST_SUITE_P(Extremes, OpacityOne, ::testing::Values(0.98, 1.0));

// ---------------------------------------------------------------------------- file volumes

struct FloatVolumeCase {
  std::string name;
  std::string format;  // raw | nrrd
  std::vector<float> values;  // cycled over the voxels
};

// Renders a float32 file volume, checks the image is finite, the geometry invariants hold, and replay at
// data fidelity reproduces the image exactly.
void render_and_replay(const std::string& spec, const std::string& transfer, const TempDir& dir,
                       bool expect_opaque_pixels) {
  Scene scene(shaded_request(spec, transfer, false));
  EXPECT_LT(scene.header.volume().value_lo(), scene.header.volume().value_hi())
      << "the value range maps nothing to 65535";
  EXPECT_TRUE(std::isfinite(scene.header.volume().value_lo()) && std::isfinite(scene.header.volume().value_hi()));
  std::vector<vt::RenderedFrame> frames;
  frames.push_back(scene.render(kView));
  frames.push_back(scene.render(camera(0, 0, 3), 1, 1));
  for (const auto& f : frames) {
    check_frame(scene, f);
    ASSERT_TRUE(image_finite(f.image)) << "NaN or Inf in the image";
    for (float v : f.image.rgba) {
      ASSERT_GE(v, 0.f);
      ASSERT_LE(v, 1.f);
    }
  }
  if (expect_opaque_pixels) {
    float max_alpha = 0;
    for (size_t i = 3; i < frames[0].image.rgba.size(); i += 4) max_alpha = std::max(max_alpha, frames[0].image.rgba[i]);
    EXPECT_GT(max_alpha, 0.f) << "the case renders nothing visible and would not exercise shading";
  }
  write_trace(dir.file("v.trace"), scene.header, frames);
  volmem::TraceReader reader(dir.file("v.trace"));
  pb::MemoryConfig cfg = volmem::replay::load_memory_config(memory_config("paper"), {});
  volmem::replay::ReplayOptions opt;
  opt.fidelity = volmem::replay::Fidelity::kData;
  opt.threads = 1;
  const pb::ReplayReport rep = volmem::replay::run_replay(reader, cfg, opt);
  EXPECT_EQ(rep.image().differing_pixels(), 0u);
  EXPECT_EQ(rep.image().max_abs_error(), 0.0);
  EXPECT_EQ(rep.totals().hazards(), 0u);
}

void PrintTo(const FloatVolumeCase& c, std::ostream* os) { *os << c.name; }

class FloatVolumes : public ::testing::TestWithParam<FloatVolumeCase> {};
TEST_P(FloatVolumes, ImageStaysFinite) {
  const FloatVolumeCase& fc = GetParam();
  TempDir dir;
  const uint32_t dims[3] = {9, 8, 7};
  std::vector<float> data(size_t(dims[0]) * dims[1] * dims[2]);
  std::mt19937 rng(7);
  for (size_t i = 0; i < data.size(); ++i) data[i] = fc.values[rng() % fc.values.size()];
  std::string spec;
  if (fc.format == "raw") {
    volmem::write_raw_volume(dir.file("v.raw"), dims, volmem::VoxelType::kFloat32, data.data());
    spec = "file:" + dir.file("v.raw") + ",dims=9x8x7,type=float32";
  } else {
    volmem::write_nrrd_volume(dir.file("v.nrrd"), dims, volmem::VoxelType::kFloat32, data.data(), false);
    spec = "file:" + dir.file("v.nrrd");
  }
  // Opaque in the upper half of the normalised range, so both flat and steep regions are shaded.
  const std::string tf = dir.write("tf.pbtxt",
                                   "points { value: 0 alpha: 0 }\npoints { value: 0.4 alpha: 0 }\n"
                                   "points { value: 0.6 r: 0.8 alpha: 0.7 }\npoints { value: 1 g: 0.3 alpha: 0.9 }\n");
  render_and_replay(spec, tf, dir, true);
}

const float kDenormMin = std::numeric_limits<float>::denorm_min();
INSTANTIATE_TEST_SUITE_P(
    Extremes, FloatVolumes,
    ::testing::Values(FloatVolumeCase{"huge_raw", "raw", {0.f, 1e30f, 5e29f, -1e30f}},
                      FloatVolumeCase{"huge_nrrd", "nrrd", {1e30f, 2e30f, 3e30f}},
                      FloatVolumeCase{"float_max_span", "raw", {-FLT_MAX, FLT_MAX, 0.f}},
                      FloatVolumeCase{"tiny_raw", "raw", {1e-30f, 2e-30f, 3e-30f}},
                      FloatVolumeCase{"tiny_nrrd", "nrrd", {0.f, 1e-30f}},
                      FloatVolumeCase{"denormal", "raw", {kDenormMin, 2 * kDenormMin, 1e-40f, 0.f}},
                      FloatVolumeCase{"denormal_nrrd", "nrrd", {1e-41f, 1e-39f, 3e-39f}},
                      FloatVolumeCase{"mixed_magnitudes", "nrrd", {1e-38f, 1e30f, -1e-30f, kDenormMin, 1.f}},
                      FloatVolumeCase{"with_inf_and_nan", "raw",
                                      {0.f, 1.f, std::numeric_limits<float>::infinity(),
                                       -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()}}),
    [](const auto& info) { return info.param.name; });

// Constant volumes: the gradient is exactly zero everywhere, so shading must take its flat-region branch
// (no normalisation of a zero vector): every lit pixel has the same colour-to-opacity ratio.
class ConstantVolumes : public ::testing::TestWithParam<std::string> {};
TEST_P(ConstantVolumes, ZeroGradientGivesNoNaN) {
  TempDir dir;
  const uint32_t dims[3] = {8, 8, 8};
  const std::string kind = GetParam();
  std::string spec;
  if (kind == "uint8") {
    std::vector<uint8_t> data(512, 200);
    volmem::write_raw_volume(dir.file("c.raw"), dims, volmem::VoxelType::kUint8, data.data());
    spec = "file:" + dir.file("c.raw") + ",dims=8x8x8,type=uint8";
  } else {
    const float value = kind.rfind("float_huge", 0) == 0 ? 1e30f : kind == "float_denormal" ? kDenormMin : 0.5f;
    std::vector<float> data(512, value);
    if (kind.find("raw") != std::string::npos) {
      volmem::write_raw_volume(dir.file("c.raw"), dims, volmem::VoxelType::kFloat32, data.data());
      spec = "file:" + dir.file("c.raw") + ",dims=8x8x8,type=float32";
    } else {
      volmem::write_nrrd_volume(dir.file("c.nrrd"), dims, volmem::VoxelType::kFloat32, data.data(), false);
      spec = "file:" + dir.file("c.nrrd");
    }
  }
  const std::string tf = flat_transfer(dir, "half", 0.3);
  Scene scene(shaded_request(spec, tf, false));
  EXPECT_LT(scene.header.volume().value_lo(), scene.header.volume().value_hi());
  const vt::RenderedFrame rf = scene.render(kView);
  check_frame(scene, rf);
  ASSERT_TRUE(image_finite(rf.image));
  double ratio = -1;
  uint32_t lit = 0;
  for (uint32_t i = 0; i < rf.image.width * rf.image.height; ++i) {
    const float* p = &rf.image.rgba[size_t(i) * 4];
    if (p[3] < 1e-3f) continue;
    ++lit;
    if (ratio < 0) ratio = p[0] / p[3];
    EXPECT_NEAR(p[0] / p[3], ratio, 1e-4) << "pixel " << i;
  }
  EXPECT_GT(lit, 0u);
  render_and_replay(spec, tf, dir, true);
}
INSTANTIATE_TEST_SUITE_P(Extremes, ConstantVolumes,
                         ::testing::Values("uint8", "float_half", "float_huge", "float_huge_raw", "float_denormal"));

}  // namespace
}  // namespace extremes
