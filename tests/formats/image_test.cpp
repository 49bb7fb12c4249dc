// Images: PNG round trip (8-bit quantisation), exact form bit for bit, corrupt files refused, and the
// comparison's PSNR / max error / differing-pixel count.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <limits>

#include "image.h"
#include "status.h"
#include "temp_dir.h"

namespace volmem {
namespace {

using testing::TempDir;

Image gradient(uint32_t w, uint32_t h) {
  Image img = make_image(w, h);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x) {
      float* p = img.pixel(x, y);
      p[0] = float(x) / float(w);
      p[1] = float(y) / float(h);
      p[2] = 0.1234567f;
      p[3] = float(x + y) / float(w + h);
    }
  return img;
}

bool no_temporaries_left(const TempDir& dir) {
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    if (e.path().filename().string().find(".tmp.") != std::string::npos) return false;
  return true;
}

TEST(Png, RoundTripQuantisesToEightBits) {
  TempDir dir;
  Image img = gradient(37, 21);
  img.pixel(0, 0)[0] = -0.5f;                                   // clamps to 0
  img.pixel(1, 0)[0] = 7.0f;                                    // clamps to 1
  img.pixel(2, 0)[0] = std::numeric_limits<float>::quiet_NaN();  // NaN writes 0
  write_png(dir.file("a.png"), img);
  EXPECT_TRUE(no_temporaries_left(dir));
  const Image back = read_png(dir.file("a.png"));
  ASSERT_EQ(back.width, 37u);
  ASSERT_EQ(back.height, 21u);
  for (size_t i = 0; i < img.rgba.size(); ++i) {
    const float v = std::isnan(img.rgba[i]) ? 0.f : std::clamp(img.rgba[i], 0.f, 1.f);
    ASSERT_EQ(back.rgba[i], std::round(v * 255.f) / 255.f) << "channel value " << i;
  }
  EXPECT_EQ(testing::read_all(dir.file("a.png")).substr(1, 3), "PNG");
}

TEST(Png, BadFilesAreErrorsNamingTheFile) {
  TempDir dir;
  const std::string junk = dir.write("junk.png", "definitely not a png");
  for (const std::string& p : {junk, dir.file("missing.png"), dir.path().string()}) {
    try {
      read_png(p);
      ADD_FAILURE() << p;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  }
  // truncated PNG
  write_png(dir.file("ok.png"), gradient(64, 64));
  const std::string bytes = testing::read_all(dir.file("ok.png"));
  EXPECT_THROW(read_png(dir.write("cut.png", bytes.substr(0, bytes.size() / 2))), Error);
  EXPECT_THROW(write_png(dir.file("zero.png"), make_image(0, 0)), Error);
  EXPECT_THROW(write_png(dir.file("nodir/x.png"), gradient(2, 2)), Error);
}

TEST(ExactImage, RoundTripIsBitExact) {
  TempDir dir;
  Image img = gradient(13, 7);
  img.pixel(0, 0)[0] = -0.0f;
  img.pixel(1, 0)[1] = std::numeric_limits<float>::denorm_min();
  img.pixel(2, 0)[2] = std::bit_cast<float>(0x7fc01234u);  // NaN with a payload
  img.pixel(3, 0)[3] = std::numeric_limits<float>::infinity();
  write_exact_image(dir.file("a.vmimg"), img);
  EXPECT_TRUE(no_temporaries_left(dir));
  const std::string bytes = testing::read_all(dir.file("a.vmimg"));
  ASSERT_EQ(bytes.size(), 24u + 13 * 7 * 16);
  EXPECT_EQ(bytes.substr(0, 5), "VMIMG");
  EXPECT_EQ(bytes[5], 1);
  EXPECT_EQ(static_cast<unsigned char>(bytes[8]), 13);  // width, little-endian
  EXPECT_EQ(static_cast<unsigned char>(bytes[12]), 7);  // height
  const Image back = read_exact_image(dir.file("a.vmimg"));
  ASSERT_EQ(back.width, img.width);
  ASSERT_EQ(back.height, img.height);
  for (size_t i = 0; i < img.rgba.size(); ++i)
    ASSERT_EQ(std::bit_cast<uint32_t>(back.rgba[i]), std::bit_cast<uint32_t>(img.rgba[i])) << i;
  EXPECT_EQ(compare_images(img, back).differing_pixels, 0u);
}

TEST(ExactImage, DamagedFilesAreRefused) {
  TempDir dir;
  write_exact_image(dir.file("ok.vmimg"), gradient(8, 8));
  const std::string good = testing::read_all(dir.file("ok.vmimg"));
  struct Case {
    std::string name, bytes, words;
  };
  std::string flipped = good;
  flipped[100] ^= 1;
  std::string version = good;
  version[5] = 9;
  std::string magic = good;
  magic[0] = 'X';
  std::string channels = good;
  channels[16] = 3;
  std::string huge = good;
  huge[11] = 0x7f;  // width 2^30+
  const Case cases[] = {{"flip.vmimg", flipped, "checksum"},   {"version.vmimg", version, "version 9"},
                        {"magic.vmimg", magic, "magic"},       {"channels.vmimg", channels, "channels"},
                        {"huge.vmimg", huge, "too large"},     {"cut.vmimg", good.substr(0, 500), "truncated"},
                        {"head.vmimg", good.substr(0, 10), "truncated"}, {"long.vmimg", good + "x", "trailing"},
                        {"empty.vmimg", "", "truncated"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string p = dir.write(c.name, c.bytes);
    try {
      read_exact_image(p);
      ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(c.words), std::string::npos) << e.what();
    }
  }
}

TEST(CompareImages, IdenticalImages) {
  const Image a = gradient(16, 9);
  const ImageDiff d = compare_images(a, a);
  EXPECT_EQ(d.differing_pixels, 0u);
  EXPECT_EQ(d.pixels, 16u * 9);
  EXPECT_EQ(d.max_abs_error, 0);
  EXPECT_TRUE(std::isinf(d.psnr_db) && d.psnr_db > 0) << "identical images: infinite PSNR";
}

TEST(CompareImages, OneChangedPixel) {
  const Image a = gradient(16, 9);
  Image b = a;
  b.pixel(5, 3)[1] += 0.25f;
  b.pixel(5, 3)[3] -= 0.125f;
  const ImageDiff d = compare_images(a, b);
  EXPECT_EQ(d.differing_pixels, 1u);
  const double e1 = std::fabs(double(b.pixel(5, 3)[1]) - a.pixel(5, 3)[1]);
  const double e3 = std::fabs(double(b.pixel(5, 3)[3]) - a.pixel(5, 3)[3]);
  EXPECT_DOUBLE_EQ(d.max_abs_error, std::max(e1, e3));
  const double mse = (e1 * e1 + e3 * e3) / (16.0 * 9 * 4);
  EXPECT_NEAR(d.psnr_db, 10 * std::log10(1 / mse), 1e-9);
  EXPECT_GT(d.psnr_db, 30);
  EXPECT_LT(d.psnr_db, 60);
}

TEST(CompareImages, TinyBitDifferenceCountsAndNaNIsMaximal) {
  const Image a = gradient(4, 4);
  Image b = a;
  b.pixel(0, 1)[0] = std::nextafter(a.pixel(0, 1)[0], 2.0f);
  b.pixel(3, 3)[2] = std::numeric_limits<float>::quiet_NaN();
  const ImageDiff d = compare_images(a, b);
  EXPECT_EQ(d.differing_pixels, 2u);
  EXPECT_EQ(d.max_abs_error, 1.0);
  EXPECT_TRUE(std::isfinite(d.psnr_db));
}

TEST(CompareImages, SizeMismatchThrows) {
  EXPECT_THROW(compare_images(gradient(4, 4), gradient(4, 5)), Error);
}

}  // namespace
}  // namespace volmem
