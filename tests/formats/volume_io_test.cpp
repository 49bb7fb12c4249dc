// File volumes: every format round-trips files written here (raw, NRRD raw/gzip, NIfTI .nii/.nii.gz,
// .den in both byte orders), the real MRI head opens, and every malformed input is a volmem::Error
// that names the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numeric>
#include <set>

#include "status.h"
#include "temp_dir.h"
#include "volume.h"
#include "volume_write.h"

namespace volmem {
namespace {

using testing::TempDir;

constexpr uint32_t kDims[3] = {5, 4, 3};  // odd, non-cubic: catches swapped axes
constexpr size_t kN = 5 * 4 * 3;

std::vector<uint8_t> u8_data() {
  std::vector<uint8_t> v(kN);
  for (size_t i = 0; i < kN; ++i) v[i] = static_cast<uint8_t>((i * 37 + 11) % 256);
  return v;
}
std::vector<uint16_t> u16_data() {
  std::vector<uint16_t> v(kN);
  for (size_t i = 0; i < kN; ++i) v[i] = static_cast<uint16_t>(1000 + (i * 977) % 40000);
  return v;
}
std::vector<float> f32_data() {
  std::vector<float> v(kN);
  for (size_t i = 0; i < kN; ++i) v[i] = static_cast<float>(std::sin(double(i)) * 1000.0);
  return v;
}

template <class T>
std::vector<uint16_t> expected_quantised(const std::vector<T>& v, double lo, double hi) {
  std::vector<uint16_t> q(v.size());
  for (size_t i = 0; i < v.size(); ++i) q[i] = quantise_value(v[i], lo, hi);
  return q;
}
template <class T>
std::pair<double, double> finite_range(const std::vector<T>& v) {
  double lo = INFINITY, hi = -INFINITY;
  for (T x : v)
    if (std::isfinite(double(x))) lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
  return {lo, hi};
}

// Opens spec and checks dims, range and every voxel (via one whole-volume box and per-voxel boxes).
void expect_volume(const std::string& spec, const std::vector<uint16_t>& want, double lo, double hi,
                   VoxelType type) {
  SCOPED_TRACE(spec);
  auto v = open_volume(spec);
  const VolumeInfo& info = v->info();
  ASSERT_EQ(info.dims[0], kDims[0]);
  ASSERT_EQ(info.dims[1], kDims[1]);
  ASSERT_EQ(info.dims[2], kDims[2]);
  EXPECT_EQ(info.source_type, type);
  EXPECT_DOUBLE_EQ(info.value_lo, lo);
  EXPECT_DOUBLE_EQ(info.value_hi, hi);
  EXPECT_FALSE(info.procedural);
  EXPECT_EQ(info.spec, spec);
  EXPECT_EQ(materialise(*v), want);
  uint16_t one = 0;
  v->read_box(4, 3, 2, 1, 1, 1, &one);  // the last voxel: x fastest, z slowest
  EXPECT_EQ(one, want[kN - 1]);
  v->read_box(1, 2, 1, 1, 1, 1, &one);
  EXPECT_EQ(one, want[1 + 2 * 5 + 1 * 20]);
}

TEST(RawVolume, Uint8RoundTripsWithFixedRange) {
  TempDir dir;
  const auto data = u8_data();
  write_raw_volume(dir.file("a.raw"), kDims, VoxelType::kUint8, data.data());
  std::vector<uint16_t> want(kN);
  for (size_t i = 0; i < kN; ++i) want[i] = static_cast<uint16_t>(data[i] * 257);  // 255 -> 65535 exactly
  expect_volume("file:" + dir.file("a.raw") + ",dims=5x4x3,type=uint8", want, 0, 255, VoxelType::kUint8);
}

TEST(RawVolume, Uint16BothByteOrdersAndHeaderSkip) {
  TempDir dir;
  const auto data = u16_data();
  auto [lo, hi] = finite_range(data);
  const auto want = expected_quantised(data, lo, hi);
  write_raw_volume(dir.file("le.bin"), kDims, VoxelType::kUint16, data.data(), false, 0);
  write_raw_volume(dir.file("be.bin"), kDims, VoxelType::kUint16, data.data(), true, 17);
  expect_volume("file:" + dir.file("le.bin") + ",dims=5x4x3,type=uint16", want, lo, hi, VoxelType::kUint16);
  expect_volume("file:" + dir.file("be.bin") + ",dims=5x4x3,type=uint16,endian=big,header=17", want, lo, hi,
                VoxelType::kUint16);
  EXPECT_EQ(want.front(), 0);  // data[0] = 1000 is the minimum
}

TEST(RawVolume, Float32NonFiniteValuesAreMappedNotPropagated) {
  TempDir dir;
  auto data = f32_data();
  data[3] = std::numeric_limits<float>::quiet_NaN();
  data[7] = std::numeric_limits<float>::infinity();
  data[9] = -std::numeric_limits<float>::infinity();
  auto [lo, hi] = finite_range(data);
  write_raw_volume(dir.file("f.raw"), kDims, VoxelType::kFloat32, data.data());
  auto want = expected_quantised(data, lo, hi);
  EXPECT_EQ(want[3], 0);
  EXPECT_EQ(want[7], 65535);
  EXPECT_EQ(want[9], 0);
  expect_volume("file:" + dir.file("f.raw") + ",dims=5x4x3,type=float32", want, lo, hi, VoxelType::kFloat32);
}

TEST(RawVolume, ConstantVolumeGetsUnitRangeAndSpacingKey) {
  TempDir dir;
  std::vector<float> data(kN, 42.5f);
  write_raw_volume(dir.file("c.raw"), kDims, VoxelType::kFloat32, data.data());
  auto v = open_volume("file:" + dir.file("c.raw") + ",dims=5x4x3,type=float32,spacing=0.5x1x2.5");
  EXPECT_DOUBLE_EQ(v->info().value_lo, 42.5);
  EXPECT_DOUBLE_EQ(v->info().value_hi, 43.5);
  EXPECT_DOUBLE_EQ(v->info().spacing[0], 0.5);
  EXPECT_DOUBLE_EQ(v->info().spacing[2], 2.5);
  EXPECT_EQ(materialise(*v), std::vector<uint16_t>(kN, 0));
}

TEST(RawVolume, HugeTinyAndDenormalFloatsQuantiseLinearly) {
  TempDir dir;
  const uint32_t dims[3] = {3, 1, 1};
  const float huge[3] = {-3e38f, 0.f, 3e38f};
  write_raw_volume(dir.file("huge.raw"), dims, VoxelType::kFloat32, huge);
  auto v = open_volume("file:" + dir.file("huge.raw") + ",dims=3x1x1,type=float32");
  EXPECT_EQ(materialise(*v), (std::vector<uint16_t>{0, 32768, 65535}));
  const float dm = std::numeric_limits<float>::denorm_min();
  const float denormal[3] = {dm, 2 * dm, 3 * dm};
  write_raw_volume(dir.file("den.raw"), dims, VoxelType::kFloat32, denormal);
  v = open_volume("file:" + dir.file("den.raw") + ",dims=3x1x1,type=float32");
  EXPECT_GT(v->info().value_hi, v->info().value_lo);
  EXPECT_EQ(materialise(*v), (std::vector<uint16_t>{0, 32768, 65535}));
  const float big_constant[3] = {1e20f, 1e20f, 1e20f};
  write_raw_volume(dir.file("const.raw"), dims, VoxelType::kFloat32, big_constant);
  v = open_volume("file:" + dir.file("const.raw") + ",dims=3x1x1,type=float32");
  EXPECT_GT(v->info().value_hi, v->info().value_lo) << "lo + 1 == lo at 1e20: the range must still be positive";
  EXPECT_EQ(materialise(*v), (std::vector<uint16_t>{0, 0, 0}));
  // float64 data spanning nearly the whole double range (NRRD accepts double)
  const double wide[3] = {-1e308, 0, 1e308};
  const std::string p = dir.write("wide.nrrd", "NRRD0004\ntype: double\ndimension: 3\nsizes: 3 1 1\nendian: little\nencoding: raw\n\n" +
                                                    std::string(reinterpret_cast<const char*>(wide), sizeof wide));
  EXPECT_EQ(materialise(*open_volume("file:" + p)), (std::vector<uint16_t>{0, 32768, 65535}));
}

class NrrdVolume : public ::testing::TestWithParam<bool> {};  // param: gzip encoding

TEST_P(NrrdVolume, AllThreeTypesRoundTrip) {
  TempDir dir;
  const bool gz = GetParam();
  const double spacing[3] = {0.5, 0.75, 2};
  const auto u8 = u8_data();
  const auto u16 = u16_data();
  const auto f32 = f32_data();
  write_nrrd_volume(dir.file("u8.nrrd"), kDims, VoxelType::kUint8, u8.data(), gz, spacing);
  write_nrrd_volume(dir.file("u16.nrrd"), kDims, VoxelType::kUint16, u16.data(), gz, spacing);
  write_nrrd_volume(dir.file("f32.nrrd"), kDims, VoxelType::kFloat32, f32.data(), gz, spacing);
  std::vector<uint16_t> want8(kN);
  for (size_t i = 0; i < kN; ++i) want8[i] = static_cast<uint16_t>(u8[i] * 257);
  expect_volume("file:" + dir.file("u8.nrrd"), want8, 0, 255, VoxelType::kUint8);
  auto [lo16, hi16] = finite_range(u16);
  expect_volume("file:" + dir.file("u16.nrrd"), expected_quantised(u16, lo16, hi16), lo16, hi16, VoxelType::kUint16);
  auto [lo, hi] = finite_range(f32);
  expect_volume("file:" + dir.file("f32.nrrd"), expected_quantised(f32, lo, hi), lo, hi, VoxelType::kFloat32);
  auto v = open_volume("file:" + dir.file("f32.nrrd"));
  EXPECT_DOUBLE_EQ(v->info().spacing[0], 0.5);
  EXPECT_DOUBLE_EQ(v->info().spacing[1], 0.75);
  EXPECT_DOUBLE_EQ(v->info().spacing[2], 2);
}

INSTANTIATE_TEST_SUITE_P(Encodings, NrrdVolume, ::testing::Values(false, true),
                         [](const auto& p) { return p.param ? "gzip" : "raw"; });

TEST(NrrdVolume, SignedShortIsConverted) {
  TempDir dir;
  std::string body;
  std::vector<int16_t> v(kN);
  for (size_t i = 0; i < kN; ++i) v[i] = static_cast<int16_t>(int(i) * 100 - 3000);
  body.assign(reinterpret_cast<const char*>(v.data()), kN * 2);
  const std::string path = dir.write("s.nrrd", "NRRD0004\ntype: short\ndimension: 3\nsizes: 5 4 3\nendian: little\nencoding: raw\n\n" + body);
  auto vol = open_volume("file:" + path);
  EXPECT_DOUBLE_EQ(vol->info().value_lo, -3000);
  EXPECT_DOUBLE_EQ(vol->info().value_hi, 100.0 * (kN - 1) - 3000);
  const auto q = materialise(*vol);
  EXPECT_EQ(q.front(), 0);
  EXPECT_EQ(q.back(), 65535);
}

TEST(NrrdVolume, BigEndianGzipIsSwapped) {
  TempDir dir;
  const auto v = u16_data();
  std::string be(kN * 2, '\0');
  for (size_t i = 0; i < kN; ++i) be[2 * i] = static_cast<char>(v[i] >> 8), be[2 * i + 1] = static_cast<char>(v[i] & 0xff);
  const std::string path = dir.write(
      "be.nrrd", "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 5 4 3\nendian: big\nencoding: gzip\nbyte skip: 3\n\n" +
                     gzip_bytes("xyz" + be));
  auto [lo, hi] = finite_range(v);
  expect_volume("file:" + path, expected_quantised(v, lo, hi), lo, hi, VoxelType::kUint16);
}

struct NiftiCase {
  const char* name;
  bool big_endian;
  friend void PrintTo(const NiftiCase& c, std::ostream* os) { *os << c.name << (c.big_endian ? " big" : " little"); }
};
class NiftiVolume : public ::testing::TestWithParam<NiftiCase> {};

TEST_P(NiftiVolume, AllThreeTypesRoundTrip) {
  TempDir dir;
  const std::string name = GetParam().name;
  const bool be = GetParam().big_endian;
  const double spacing[3] = {1.25, 1.5, 3};
  const auto u8 = u8_data();
  const auto u16 = u16_data();
  const auto f32 = f32_data();
  write_nifti_volume(dir.file("u8" + name), kDims, VoxelType::kUint8, u8.data(), spacing, be);
  write_nifti_volume(dir.file("u16" + name), kDims, VoxelType::kUint16, u16.data(), spacing, be);
  write_nifti_volume(dir.file("f32" + name), kDims, VoxelType::kFloat32, f32.data(), spacing, be);
  std::vector<uint16_t> want8(kN);
  for (size_t i = 0; i < kN; ++i) want8[i] = static_cast<uint16_t>(u8[i] * 257);
  expect_volume("file:" + dir.file("u8" + name), want8, 0, 255, VoxelType::kUint8);
  auto [lo16, hi16] = finite_range(u16);
  expect_volume("file:" + dir.file("u16" + name), expected_quantised(u16, lo16, hi16), lo16, hi16, VoxelType::kUint16);
  auto [lo, hi] = finite_range(f32);
  expect_volume("file:" + dir.file("f32" + name), expected_quantised(f32, lo, hi), lo, hi, VoxelType::kFloat32);
  auto v = open_volume("file:" + dir.file("f32" + name));
  EXPECT_DOUBLE_EQ(v->info().spacing[0], 1.25);
  EXPECT_DOUBLE_EQ(v->info().spacing[1], 1.5);
  EXPECT_DOUBLE_EQ(v->info().spacing[2], 3);
}

INSTANTIATE_TEST_SUITE_P(Files, NiftiVolume,
                         ::testing::Values(NiftiCase{".nii", false}, NiftiCase{".nii.gz", false},
                                           NiftiCase{".nii", true}, NiftiCase{".nii.gz", true}),
                         [](const auto& p) {
                           return std::string(p.param.big_endian ? "big_" : "little_") +
                                  (std::string(p.param.name) == ".nii" ? "nii" : "nii_gz");
                         });

TEST(NiftiVolume, SclSlopeIsApplied) {
  TempDir dir;
  const auto u8 = u8_data();
  write_nifti_volume(dir.file("s.nii"), kDims, VoxelType::kUint8, u8.data());
  std::string bytes = testing::read_all(dir.file("s.nii"));
  const float slope = 2, inter = -10;
  std::memcpy(&bytes[112], &slope, 4);
  std::memcpy(&bytes[116], &inter, 4);
  auto v = open_volume("file:" + dir.write("s.nii", bytes));
  auto [lo, hi] = finite_range(u8);
  EXPECT_DOUBLE_EQ(v->info().value_lo, lo * 2 - 10);  // scaled data take the min/max rule
  EXPECT_DOUBLE_EQ(v->info().value_hi, hi * 2 - 10);
}

// A NIfTI file's qform/sform orientation is reported in VolumeInfo.orientation (tracegen info --volume)
// and not applied: the voxels come back in file order.
TEST(NiftiVolume, OrientationIsReportedAsIgnored) {
  TempDir dir;
  const auto u8 = u8_data();
  write_nifti_volume(dir.file("o.nii"), kDims, VoxelType::kUint8, u8.data());
  EXPECT_NE(open_volume("file:" + dir.file("o.nii"))->info().orientation.find("qform_code 0"), std::string::npos);
  EXPECT_NE(open_volume("file:" + dir.file("o.nii"))->info().orientation.find("no orientation given"), std::string::npos);
  std::string bytes = testing::read_all(dir.file("o.nii"));
  const int16_t qform = 1, sform = 2;
  std::memcpy(&bytes[252], &qform, 2);
  std::memcpy(&bytes[254], &sform, 2);
  const float srow[3][4] = {{-2, 0, 0, 10}, {0, 0, 1, 0}, {0, 1, 0, 0}};  // i: R->L, j: I->S, k: P->A
  std::memcpy(&bytes[280], srow, sizeof srow);
  std::vector<uint16_t> want(kN);
  for (size_t i = 0; i < kN; ++i) want[i] = static_cast<uint16_t>(u8[i] * 257);
  expect_volume("file:" + dir.write("o2.nii", bytes), want, 0, 255, VoxelType::kUint8);  // not reoriented
  const std::string o = open_volume("file:" + dir.file("o2.nii"))->info().orientation;
  for (const char* part : {"qform_code 1 (Scanner Anat)", "sform_code 2 (Aligned Anat)", "by the sform",
                           "i Right-to-Left", "j Inferior-to-Superior", "k Posterior-to-Anterior", "ignored"})
    EXPECT_NE(o.find(part), std::string::npos) << part << " in: " << o;
  write_den_volume(dir.file("o.den"), kDims, u8.data());
  EXPECT_EQ(open_volume("file:" + dir.file("o.den"))->info().orientation, "");
}

// Commas separate the spec's keys; "\," is a comma inside the path, "\\" a backslash before a comma, a
// backslash before anything else is literal.
TEST(VolumeSpec, CommaInAPathIsEscaped) {
  TempDir dir;
  const auto u8 = u8_data();
  std::vector<uint16_t> want(kN);
  for (size_t i = 0; i < kN; ++i) want[i] = static_cast<uint16_t>(u8[i] * 257);
  write_raw_volume(dir.file("a,b.raw"), kDims, VoxelType::kUint8, u8.data());
  expect_volume("file:" + dir.file("a\\,b.raw") + ",dims=5x4x3,type=uint8", want, 0, 255, VoxelType::kUint8);
  write_nifti_volume(dir.file("scan,v2,final.nii"), kDims, VoxelType::kUint8, u8.data());
  expect_volume("file:" + dir.file("scan\\,v2\\,final.nii"), want, 0, 255, VoxelType::kUint8);
  write_den_volume(dir.file("back\\slash.den"), kDims, u8.data());  // a backslash not before a comma
  expect_volume("file:" + dir.file("back\\slash.den"), want, 0, 255, VoxelType::kUint8);
  write_raw_volume(dir.file("end\\"), kDims, VoxelType::kUint8, u8.data());  // a name ending in a backslash
  expect_volume("file:" + dir.file("end\\\\") + ",dims=5x4x3,type=uint8", want, 0, 255, VoxelType::kUint8);
  // unescaped, the comma ends the path and the rest is no key=value: the message says how to escape it
  try {
    (void)open_volume("file:" + dir.file("scan,v2,final.nii"));
    ADD_FAILURE() << "an unescaped comma was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'v2': expected key=value (a comma in a path is written \\,)"), std::string::npos)
        << e.what();
  }
  EXPECT_NE(volume_spec_help().find("\\,"), std::string::npos) << "the help text documents the escape";
}

TEST(DenVolume, BothByteOrdersRoundTrip) {
  TempDir dir;
  const auto u8 = u8_data();
  std::vector<uint16_t> want(kN);
  for (size_t i = 0; i < kN; ++i) want[i] = static_cast<uint16_t>(u8[i] * 257);
  write_den_volume(dir.file("le.den"), kDims, u8.data(), false);
  write_den_volume(dir.file("be.den"), kDims, u8.data(), true);
  EXPECT_NE(testing::read_all(dir.file("le.den")).substr(0, 2), testing::read_all(dir.file("be.den")).substr(0, 2));
  expect_volume("file:" + dir.file("le.den"), want, 0, 255, VoxelType::kUint8);
  expect_volume("file:" + dir.file("be.den"), want, 0, 255, VoxelType::kUint8);
}

TEST(DenVolume, BrainsmallOpensWithAPlausibleHistogram) {
  const std::string path = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "libvolpack1-dev not installed (scripts/setup.sh installs it)";
  auto v = open_volume("file:" + path);
  ASSERT_EQ(v->info().dims[0], 128u);
  ASSERT_EQ(v->info().dims[1], 128u);
  ASSERT_EQ(v->info().dims[2], 84u);
  EXPECT_EQ(v->info().source_type, VoxelType::kUint8);
  const auto q = materialise(*v);
  std::vector<uint64_t> hist(256);
  for (uint16_t x : q) {
    ASSERT_EQ(x % 257, 0) << "uint8 voxels quantise to multiples of 257";
    ++hist[x / 257];
  }
  const double n = double(q.size());
  const uint64_t distinct = std::count_if(hist.begin(), hist.end(), [](uint64_t c) { return c > 0; });
  uint64_t dark = 0, bright = 0;
  for (int i = 0; i < 256; ++i) (i < 20 ? dark : bright) += hist[i];
  EXPECT_GT(distinct, 100u) << "an MRI head has a rich histogram";
  EXPECT_GT(dark / n, 0.2) << "air around the head";
  EXPECT_GT(bright / n, 0.1) << "tissue";
  // The centre of the head is tissue, the corner is air.
  uint16_t centre = 0, corner = 0;
  v->read_box(64, 64, 42, 1, 1, 1, &centre);
  v->read_box(0, 0, 0, 1, 1, 1, &corner);
  EXPECT_GT(centre, corner);
}

// ------------------------------------------------------------------------------------ malformed input

// Expects open_volume(spec) to throw volmem::Error whose message names `file` and contains `words`.
void expect_error(const std::string& spec, const std::string& file, const std::string& words) {
  SCOPED_TRACE(spec);
  try {
    open_volume(spec);
    ADD_FAILURE() << "no error for " << spec;
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << what;
    EXPECT_NE(what.find(words), std::string::npos) << "want '" << words << "' in: " << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one-line message: " << what;
  }
}

std::string nifti_bytes() {
  TempDir dir;
  const auto u8 = u8_data();
  write_nifti_volume(dir.file("x.nii"), kDims, VoxelType::kUint8, u8.data());
  return testing::read_all(dir.file("x.nii"));
}

TEST(MalformedVolume, MissingDirectoryAndEmptyFilesForEveryFormat) {
  TempDir dir;
  for (const char* ext : {".nii", ".nii.gz", ".nrrd", ".den", ".raw"}) {
    const std::string raw_keys = std::string(ext) == ".raw" ? ",dims=2x2x2,type=uint8" : "";
    const std::string missing = dir.file(std::string("missing") + ext);
    expect_error("file:" + missing + raw_keys, missing, "No such file");
    const std::string d = dir.file(std::string("adir") + ext);
    std::filesystem::create_directory(d);
    expect_error("file:" + d + raw_keys, d, "directory");
    const std::string empty = dir.write(std::string("empty") + ext, "");
    expect_error("file:" + empty + raw_keys, empty, "empty");
  }
}

TEST(MalformedVolume, Raw) {
  TempDir dir;
  const std::string p = dir.write("short.raw", std::string(7, 'a'));
  expect_error("file:" + p + ",dims=2x2x2,type=uint8", p, "truncated");
  expect_error("file:" + p + ",dims=2x2x2,type=uint8,header=4", p, "truncated");
  const std::string q = dir.write("long.raw", std::string(9, 'a'));
  expect_error("file:" + q + ",dims=2x2x2,type=uint8", q, "longer than expected");
  expect_error("file:" + p + ",type=uint8", p, "needs dims");
  expect_error("file:" + p + ",dims=2x2x2,type=complex", p, "unknown voxel type 'complex'");
  expect_error("file:" + p + ",dims=2x2,type=uint8", p, "XxYxZ");
  expect_error("file:" + p + ",dims=2x0x2,type=uint8", p, "out of range");
  expect_error("file:" + p + ",dims=2x2x2,type=uint8,endian=middle", p, "little or big");
  expect_error("file:" + p + ",dims=2x2x2,type=uint8,colour=red", p, "valid keys: format, dims, type");
}

// teem and niftilib must not chatter on stderr: their failures arrive as one volmem::Error.
class QuietLibraries : public ::testing::Test {
 protected:
  void SetUp() override { ::testing::internal::CaptureStderr(); }
  void TearDown() override { EXPECT_EQ(::testing::internal::GetCapturedStderr(), ""); }
};
using MalformedQuietVolume = QuietLibraries;

TEST_F(MalformedQuietVolume, Nrrd) {
  TempDir dir;
  const std::string sizes = dir.write("sizes.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 4\nencoding: raw\n\n");
  expect_error("file:" + sizes, sizes, "header field 'sizes'");
  const std::string shrt = dir.write("short.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n\nabc");
  expect_error("file:" + shrt, shrt, "truncated");
  const std::string type = dir.write("type.nrrd", "NRRD0004\ntype: flot\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n\n");
  expect_error("file:" + type, type, "header field 'type'");
  const std::string ll = dir.write("ll.nrrd", "NRRD0004\ntype: long long\ndimension: 3\nsizes: 1 1 1\nendian: little\nencoding: raw\n\n12345678");
  expect_error("file:" + ll, ll, "not supported");
  const std::string dim4 = dir.write("dim4.nrrd", "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 2 2 2 2\nencoding: raw\n\n" + std::string(16, 'a'));
  expect_error("file:" + dim4, dim4, "dimension 4 not supported");
  const std::string huge = dir.write("huge.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 60000 60000 60000\nencoding: raw\n\nabc");
  expect_error("file:" + huge, huge, "exceeds");
  const std::string garbage = dir.write("garbage.nrrd", "this is not a nrrd file at all\n");
  expect_error("file:" + garbage, garbage, "header");
  // a gzip stream cut in half
  std::vector<float> v(4096);
  for (size_t i = 0; i < v.size(); ++i) v[i] = std::sin(float(i));
  const uint32_t dims[3] = {16, 16, 16};
  write_nrrd_volume(dir.file("gz.nrrd"), dims, VoxelType::kFloat32, v.data(), true);
  std::string bytes = testing::read_all(dir.file("gz.nrrd"));
  const std::string cut = dir.write("cut.nrrd", bytes.substr(0, bytes.size() / 2));
  expect_error("file:" + cut, cut, "data");
  expect_error("file:" + cut + ",dims=1x1x1", cut, "valid keys: format");
}

TEST_F(MalformedQuietVolume, Nifti) {
  TempDir dir;
  std::string noise(200, '\0');
  for (size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<char>((i * 7919 + 13) % 251);
  const std::string gz_noise = dir.write("noise.nii.gz", noise);
  expect_error("file:" + gz_noise, gz_noise, "gzip");
  const std::string nii_noise = dir.write("noise.nii", noise);
  expect_error("file:" + nii_noise, nii_noise, "truncated");
  const std::string good = nifti_bytes();
  expect_error("file:" + dir.write("trunc.nii", good.substr(0, good.size() - 5)), "trunc.nii", "truncated");
  // a compressed image cut in half: the header survives, the data does not
  std::vector<uint8_t> noisy(40 * 40 * 40);
  for (size_t i = 0; i < noisy.size(); ++i) noisy[i] = static_cast<uint8_t>((i * 2654435761u) >> 13);
  const uint32_t big_dims[3] = {40, 40, 40};
  write_nifti_volume(dir.file("big.nii.gz"), big_dims, VoxelType::kUint8, noisy.data());
  const std::string gz = testing::read_all(dir.file("big.nii.gz"));
  expect_error("file:" + dir.write("trunc.nii.gz", gz.substr(0, gz.size() / 2)), "trunc.nii.gz", "data");
  expect_error("file:" + dir.write("gzhead.nii.gz", gz.substr(0, 40)), "gzhead.nii.gz", "header");
  std::string bad = good;
  bad[0] = 0x55;
  expect_error("file:" + dir.write("size.nii", bad), "size.nii", "sizeof_hdr");
  bad = good;
  bad[345] = 'X';
  expect_error("file:" + dir.write("magic.nii", bad), "magic.nii", "magic");
  bad = good;
  const int16_t complex64 = 32;
  std::memcpy(&bad[70], &complex64, 2);
  expect_error("file:" + dir.write("dtype.nii", bad), "dtype.nii", "datatype 32 not supported");
  bad = good;
  const int16_t four = 4, two = 2;
  std::memcpy(&bad[40], &four, 2);
  std::memcpy(&bad[48], &two, 2);
  expect_error("file:" + dir.write("4d.nii", bad), "4d.nii", "dim[4]");
  bad = good;
  const int16_t neg = -3;
  std::memcpy(&bad[44], &neg, 2);
  expect_error("file:" + dir.write("neg.nii", bad), "neg.nii", "dim[2]");
  bad = good;
  const float off = 20;
  std::memcpy(&bad[108], &off, 4);
  expect_error("file:" + dir.write("off.nii", bad), "off.nii", "vox_offset");
}

TEST(MalformedVolume, Den) {
  TempDir dir;
  const auto u8 = u8_data();
  write_den_volume(dir.file("ok.den"), kDims, u8.data());
  const std::string good = testing::read_all(dir.file("ok.den"));
  expect_error("file:" + dir.write("head.den", good.substr(0, 30)), "head.den", "truncated");
  expect_error("file:" + dir.write("data.den", good.substr(0, good.size() - 1)), "data.den", "truncated");
  std::string bad = good;
  bad[0] = 7;
  expect_error("file:" + dir.write("ver.den", bad), "ver.den", "map_version");
  bad = good;
  bad[58] = 9;
  expect_error("file:" + dir.write("len.den", bad), "len.den", "map_length");
  bad = good;
  bad[51] = static_cast<char>(0x80);  // map_len[0] negative
  expect_error("file:" + dir.write("neg.den", bad), "neg.den", "map_len[0]");
}

TEST(MalformedVolume, UnknownExtensionAndFormatKey) {
  TempDir dir;
  const std::string p = dir.write("vol.xyz", std::string(8, 'a'));
  expect_error("file:" + p, p, "unknown volume file type");
  expect_error("file:" + p + ",format=tiff", p, "valid: raw, nrrd, nifti, den");
  auto v = open_volume("file:" + p + ",format=raw,dims=2x2x2,type=uint8");
  EXPECT_EQ(materialise(*v), std::vector<uint16_t>(8, 97 * 257));  // uint8 keeps its fixed 0..255 range
}

TEST(MalformedVolume, BoxOutsideTheVolumeThrows) {
  TempDir dir;
  const auto u8 = u8_data();
  write_den_volume(dir.file("ok.den"), kDims, u8.data());
  auto v = open_volume("file:" + dir.file("ok.den"));
  std::vector<uint16_t> out(64);
  EXPECT_THROW(v->read_box(4, 0, 0, 2, 1, 1, out.data()), Error);
  EXPECT_THROW(v->read_box(0, 0, 0xffffffffu, 1, 1, 2, out.data()), Error);
  EXPECT_THROW(materialise(*v, 10), Error);
}

}  // namespace
}  // namespace volmem
