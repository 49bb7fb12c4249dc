// Procedural volumes: analytic values at known points, box reads equal point evaluation, any box
// decomposition gives the same voxels, huge volumes are cheap, and the spec parser lists valid keys.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "status.h"
#include "volume.h"

namespace volmem {
namespace {

// Marschner & Lobb 1994, written out independently of the library's factoring.
double ml_reference(double x, double y, double z) {
  const double pi = 3.14159265358979323846, fm = 6, alpha = 0.25;
  const double r = std::sqrt(x * x + y * y);
  const double rho = std::cos(2 * pi * fm * std::cos(pi * r / 2));
  return (1 - std::sin(pi * z / 2) + alpha * (1 + rho)) / (2 * (1 + alpha));
}

TEST(MarschnerLobb, ValuesAtKnownPoints) {
  EXPECT_NEAR(marschner_lobb(0, 0, 0), 0.6, 1e-12);   // rho(0) = cos(12 pi) = 1
  EXPECT_NEAR(marschner_lobb(0, 0, 1), 0.2, 1e-12);   // sin(pi/2) = 1
  EXPECT_NEAR(marschner_lobb(0, 0, -1), 1.0, 1e-12);  // the maximum
  // cos(pi r / 2) = 1/12 makes rho = cos(pi) = -1: with z = 1 that is the minimum 0.
  const double r_min = 2 / 3.14159265358979323846 * std::acos(1.0 / 12);
  EXPECT_NEAR(marschner_lobb(r_min, 0, 1), 0.0, 1e-12);
  EXPECT_NEAR(marschner_lobb(0, r_min, -1), 0.8, 1e-12);
  for (double x : {-0.9, -0.3, 0.1, 0.77})
    for (double z : {-0.5, 0.0, 0.6}) EXPECT_NEAR(marschner_lobb(x, 0.4, z), ml_reference(x, 0.4, z), 1e-14);
  // fm and alpha are honoured
  EXPECT_NEAR(marschner_lobb(0, 0, 0, 6, 0), 0.5, 1e-12);
}

TEST(MarschnerLobb, VoxelGridSpansMinusOneToOne) {
  auto v = open_volume("marschner-lobb:size=41");
  auto* p = dynamic_cast<const ProceduralVolume*>(v.get());
  ASSERT_NE(p, nullptr);
  EXPECT_TRUE(v->info().procedural);
  EXPECT_EQ(v->info().value_lo, 0);
  EXPECT_EQ(v->info().value_hi, 1);
  EXPECT_NEAR(p->value(20, 20, 20), 0.6, 1e-12);          // voxel 20 of 41 is the centre
  EXPECT_NEAR(p->value(20, 20, 40), 0.2, 1e-12);          // z = +1
  EXPECT_NEAR(p->value(0, 40, 0), ml_reference(-1, 1, -1), 1e-12);
  uint16_t centre = 0;
  v->read_box(20, 20, 20, 1, 1, 1, &centre);
  EXPECT_EQ(centre, 39321);  // round(0.6 * 65535)
}

TEST(SheppLogan, ValuesAtKnownPoints) {
  EXPECT_NEAR(shepp_logan_3d(0, 0, 0), 0.2, 1e-12);        // skull interior: 1 - 0.8
  EXPECT_NEAR(shepp_logan_3d(0, 0.9, 0), 1.0, 1e-12);      // inside the skull shell only
  EXPECT_NEAR(shepp_logan_3d(0.22, 0, 0), 0.0, 1e-12);     // right ventricle: 1 - 0.8 - 0.2
  EXPECT_NEAR(shepp_logan_3d(-0.22, 0, 0), 0.0, 1e-12);    // left ventricle
  EXPECT_NEAR(shepp_logan_3d(0, 0.1, 0.25), 0.3, 1e-12);   // small tumour: 0.2 + 0.1
  EXPECT_NEAR(shepp_logan_3d(0, 0.35, -0.15), 0.3, 1e-12); // the large ellipsoid 5
  EXPECT_EQ(shepp_logan_3d(0.95, 0.95, 0.95), 0.0);        // outside the head
  EXPECT_EQ(shepp_logan_3d(0, 0, 0.9), 0.0);               // c = 0.81: above the skull
}

TEST(Spheres, ShellsAlternate) {
  EXPECT_EQ(spheres_phantom(0, 0, 0, 4), 1.0);
  EXPECT_EQ(spheres_phantom(0.3, 0, 0, 4), 0.3);
  EXPECT_EQ(spheres_phantom(0, 0.6, 0, 4), 1.0);
  EXPECT_EQ(spheres_phantom(0, 0, 0.8, 4), 0.3);
  EXPECT_EQ(spheres_phantom(0.8, 0.8, 0, 4), 0.0);  // outside the unit sphere
  EXPECT_EQ(spheres_phantom(0.3, 0, 0, 2), 1.0);    // shells=2: ring 0 is [0, 0.5)
}

const char* kSpecs[] = {"marschner-lobb:dims=33x20x17", "shepp-logan:dims=33x20x17", "spheres:dims=33x20x17,shells=5",
                        "marschner-lobb:dims=33x20x17,fm=3,alpha=0.5"};

TEST(Procedural, BoxReadsEqualPointEvaluation) {
  for (const char* spec : kSpecs) {
    SCOPED_TRACE(spec);
    auto v = open_volume(spec);
    const auto& p = dynamic_cast<const ProceduralVolume&>(*v);
    std::vector<uint16_t> box(33 * 20 * 17);
    v->read_box(0, 0, 0, 33, 20, 17, box.data());
    size_t i = 0, mismatches = 0;
    for (uint32_t z = 0; z < 17; ++z)
      for (uint32_t y = 0; y < 20; ++y)
        for (uint32_t x = 0; x < 33; ++x) mismatches += box[i++] != quantise_value(p.value(x, y, z), 0, 1);
    EXPECT_EQ(mismatches, 0u);
    // and the volume is not trivial
    uint16_t lo = 65535, hi = 0;
    for (uint16_t q : box) lo = std::min(lo, q), hi = std::max(hi, q);
    EXPECT_LT(lo, 20000);
    EXPECT_GT(hi, 45000);
  }
}

// Shepp-Logan's box path classifies whole spans of a line per ellipsoid (only voxels near a surface go
// through the point test): every voxel of whole volumes, read in boxes of uneven sizes, must still equal
// point evaluation, including the voxels on and next to the ellipsoids' surfaces.
TEST(SheppLogan, BoxReadsEqualPointEvaluationEverywhere) {
  for (const char* spec : {"shepp-logan:size=97", "shepp-logan:dims=131x64x45", "shepp-logan:size=200"}) {
    SCOPED_TRACE(spec);
    auto v = open_volume(spec);
    const auto& p = dynamic_cast<const ProceduralVolume&>(*v);
    const uint32_t X = v->info().dims[0], Y = v->info().dims[1], Z = v->info().dims[2];
    size_t mismatches = 0, checked = 0;
    std::vector<uint16_t> box;
    for (uint32_t z0 = 0; z0 < Z; z0 += 23)
      for (uint32_t y0 = 0; y0 < Y; y0 += 17)
        for (uint32_t x0 = 0; x0 < X; x0 += 29) {
          const uint32_t sx = std::min(29u, X - x0), sy = std::min(17u, Y - y0), sz = std::min(23u, Z - z0);
          box.resize(size_t(sx) * sy * sz);
          v->read_box(x0, y0, z0, sx, sy, sz, box.data());
          size_t i = 0;
          for (uint32_t z = 0; z < sz; ++z)
            for (uint32_t y = 0; y < sy; ++y)
              for (uint32_t x = 0; x < sx; ++x, ++checked)
                mismatches += box[i++] != quantise_value(p.value(x0 + x, y0 + y, z0 + z), 0, 1);
        }
    EXPECT_EQ(checked, size_t(X) * Y * Z);
    EXPECT_EQ(mismatches, 0u);
  }
}

TEST(Procedural, AnyBoxDecompositionGivesTheSameVoxels) {
  const uint32_t X = 33, Y = 20, Z = 17;
  for (const char* spec : kSpecs) {
    SCOPED_TRACE(spec);
    auto v = open_volume(spec);
    std::vector<uint16_t> whole(X * Y * Z);
    v->read_box(0, 0, 0, X, Y, Z, whole.data());
    for (uint32_t edge : {1u, 4u, 7u}) {
      std::vector<uint16_t> tiled(whole.size(), 0xdead), sub(edge * edge * edge);
      for (uint32_t z0 = 0; z0 < Z; z0 += edge)
        for (uint32_t y0 = 0; y0 < Y; y0 += edge)
          for (uint32_t x0 = 0; x0 < X; x0 += edge) {
            const uint32_t sx = std::min(edge, X - x0), sy = std::min(edge, Y - y0), sz = std::min(edge, Z - z0);
            v->read_box(x0, y0, z0, sx, sy, sz, sub.data());
            for (uint32_t z = 0; z < sz; ++z)
              for (uint32_t y = 0; y < sy; ++y)
                for (uint32_t x = 0; x < sx; ++x)
                  tiled[((z0 + z) * Y + y0 + y) * X + x0 + x] = sub[(z * sy + y) * sx + x];
          }
      EXPECT_EQ(tiled, whole) << "sub-cube edge " << edge;
    }
    EXPECT_EQ(materialise(*v), whole);
  }
}

TEST(Procedural, HugeVolumesAreCheapToOpenAndPerBox) {
  const auto start = std::chrono::steady_clock::now();
  for (const char* spec : {"marschner-lobb:size=2048", "shepp-logan:size=2048", "spheres:dims=65535x65535x65535"}) {
    SCOPED_TRACE(spec);
    auto v = open_volume(spec);
    const auto& p = dynamic_cast<const ProceduralVolume&>(*v);
    const uint32_t n = v->info().dims[0];
    uint16_t box[64];
    for (uint32_t c : {0u, n / 2 - 2, n - 4}) {
      v->read_box(c, c, c, 4, 4, 4, box);
      EXPECT_EQ(box[21], quantise_value(p.value(c + 1, c + 1, c + 1), 0, 1));
    }
    EXPECT_THROW(v->read_box(n - 2, 0, 0, 4, 4, 4, box), Error);
    EXPECT_THROW(materialise(*v), Error) << "must refuse to materialise 2048^3";
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 1.0) << "opening and reading a few boxes of 2048^3 volumes must not scan them";
}

TEST(Procedural, ThreadsReadTheSameVoxels) {
  auto v = open_volume("marschner-lobb:size=48");
  std::vector<uint16_t> a(48 * 48 * 48), b(a.size());
  std::thread t1([&] { for (uint32_t z = 0; z < 48; ++z) v->read_box(0, 0, z, 48, 48, 1, a.data() + z * 48 * 48); });
  std::thread t2([&] { for (uint32_t z = 48; z-- > 0;) v->read_box(0, 0, z, 48, 48, 1, b.data() + z * 48 * 48); });
  t1.join();
  t2.join();
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, materialise(*v));
}

TEST(Procedural, DegenerateAxesSitAtTheCentre) {
  auto v = open_volume("marschner-lobb:dims=1x1x3");
  const auto& p = dynamic_cast<const ProceduralVolume&>(*v);
  EXPECT_NEAR(p.value(0, 0, 1), 0.6, 1e-12);
  EXPECT_NEAR(p.value(0, 0, 2), 0.2, 1e-12);
}

void expect_spec_error(const std::string& spec, const std::string& words) {
  SCOPED_TRACE(spec);
  try {
    open_volume(spec);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(spec.substr(0, spec.find(','))), std::string::npos) << e.what();
  }
}

TEST(VolumeSpec, ErrorsListTheValidKindsAndKeys) {
  expect_spec_error("marschner-lob:size=64", "valid kinds and keys: file:PATH");
  expect_spec_error("marschner-lob:size=64", "shepp-logan (size, dims)");
  expect_spec_error("marschner-lobb:size=64,shells=3", "valid keys: size, dims, fm, alpha");
  expect_spec_error("shepp-logan:size=64,fm=3", "valid keys: size, dims");
  expect_spec_error("spheres:size=64,bogus=1", "valid keys: size, dims, shells");
  expect_spec_error("spheres:size=0", "out of range");
  expect_spec_error("spheres:size=65536", "out of range");
  expect_spec_error("spheres:size=12abc", "not a non-negative integer");
  expect_spec_error("spheres:size=8,dims=8x8x8", "not both");
  expect_spec_error("spheres:size=8,size=9", "given twice");
  expect_spec_error("spheres:size", "expected key=value");
  expect_spec_error("spheres:size=8,,shells=2", "stray comma");
  expect_spec_error("marschner-lobb:size=8,fm=nan", "finite number");
  expect_spec_error("marschner-lobb:size=8,alpha=-1", "alpha");
  expect_spec_error("file:", "needs a path");
  EXPECT_THROW(open_volume(""), Error);
  const std::string help = volume_spec_help();
  for (const char* word : {"file:PATH", "marschner-lobb", "shepp-logan", "spheres", "shells", "endian", "header"})
    EXPECT_NE(help.find(word), std::string::npos) << word;
}

TEST(VolumeSpec, DefaultsAndDims) {
  EXPECT_EQ(open_volume("shepp-logan")->info().dims[0], 64u);
  auto v = open_volume("spheres:dims=3x5x7");
  EXPECT_EQ(v->info().dims[0], 3u);
  EXPECT_EQ(v->info().dims[1], 5u);
  EXPECT_EQ(v->info().dims[2], 7u);
  EXPECT_EQ(v->info().spec, "spheres:dims=3x5x7");
}

TEST(Quantise, RuleAtTheEdges) {
  EXPECT_EQ(quantise_value(0, 0, 1), 0);
  EXPECT_EQ(quantise_value(1, 0, 1), 65535);
  EXPECT_EQ(quantise_value(0.5, 0, 1), 32768);  // 32767.5 rounds away from zero
  EXPECT_EQ(quantise_value(-3, 0, 1), 0);
  EXPECT_EQ(quantise_value(7, 0, 1), 65535);
  EXPECT_EQ(quantise_value(NAN, 0, 1), 0);
  EXPECT_EQ(quantise_value(INFINITY, 0, 1), 65535);
  EXPECT_EQ(quantise_value(-INFINITY, 0, 1), 0);
  EXPECT_EQ(quantise_value(1e-300, 0, 1e-290), 0);
}

}  // namespace
}  // namespace volmem
