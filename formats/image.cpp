// Images (image.h): PNG through libpng's simplified API, the exact binary form, and the comparison.
//
// Exact image form ("VMIMG", version 1), all integers little-endian:
//   offset  size  field
//   0       5     magic "VMIMG"
//   5       1     version (1); a reader refuses any other value
//   6       2     reserved, zero
//   8       4     width  (uint32, >= 1)
//   12      4     height (uint32, >= 1)
//   16      4     channels (uint32, always 4: premultiplied R, G, B, A)
//   20      4     CRC-32 (zlib) of the pixel bytes that follow
//   24      16*width*height   float32 little-endian, row-major, top row first, channels interleaved
// The file is exactly 24 + 16*width*height bytes; anything else is an error. Floats are stored
// bit for bit (NaN payloads, -0.0 and denormals survive), which is what "exact" means here.
#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <limits>

#include "image.h"
#include "json_io.h"
#include "status.h"

namespace volmem {

namespace {

constexpr char kExactMagic[5] = {'V', 'M', 'I', 'M', 'G'};
constexpr uint8_t kExactVersion = 1;
constexpr size_t kExactHeaderBytes = 24;
constexpr uint64_t kMaxPixels = uint64_t{1} << 28;  // 4 GiB of float RGBA

void check_size(const std::string& path, uint64_t width, uint64_t height) {
  if (width == 0 || height == 0 || width * height > kMaxPixels || width > 0xffffffffu || height > 0xffffffffu)
    throw Error(path, "", "image size " + std::to_string(width) + "x" + std::to_string(height) +
                              " is empty or too large (at most 2^28 pixels)");
}

void put_u32(std::string& s, size_t off, uint32_t v) {
  for (int i = 0; i < 4; ++i) s[off + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}
uint32_t get_u32(const std::string& s, size_t off) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<unsigned char>(s[off + i])} << (8 * i);
  return v;
}

uint8_t to_byte(float v) {
  if (!(v > 0)) return 0;  // NaN and negatives
  if (v >= 1) return 255;
  return static_cast<uint8_t>(std::lround(v * 255.0f));
}

}  // namespace

Image make_image(uint32_t width, uint32_t height) {
  Image img;
  img.width = width;
  img.height = height;
  img.rgba.assign(size_t{width} * height * 4, 0.0f);
  return img;
}

void write_png(const std::string& path, const Image& img) {
  check_size(path, img.width, img.height);
  if (img.rgba.size() != size_t{img.width} * img.height * 4)
    throw Error(path, "", "image buffer holds " + std::to_string(img.rgba.size()) + " floats, not width*height*4");
  std::vector<uint8_t> bytes(img.rgba.size());
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = to_byte(img.rgba[i]);
  png_image pi;
  std::memset(&pi, 0, sizeof pi);
  pi.version = PNG_IMAGE_VERSION;
  pi.width = img.width;
  pi.height = img.height;
  pi.format = PNG_FORMAT_RGBA;
  png_alloc_size_t size = 0;
  if (!png_image_write_get_memory_size(pi, size, 0, bytes.data(), 0, nullptr))
    throw Error(path, "", std::string("libpng: ") + pi.message);
  std::string out(size, '\0');
  if (!png_image_write_to_memory(&pi, out.data(), &size, 0, bytes.data(), 0, nullptr))
    throw Error(path, "", std::string("libpng: ") + pi.message);
  out.resize(size);
  write_file_atomically(path, out);
}

Image read_png(const std::string& path) {
  const std::string data = read_file_bytes(path);
  png_image pi;
  std::memset(&pi, 0, sizeof pi);
  pi.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&pi, data.data(), data.size()))
    throw Error(path, "", std::string("not a readable PNG: ") + pi.message);
  if (uint64_t{pi.width} * pi.height > kMaxPixels) {
    png_image_free(&pi);
    check_size(path, pi.width, pi.height);
  }
  pi.format = PNG_FORMAT_RGBA;
  std::vector<uint8_t> bytes(PNG_IMAGE_SIZE(pi));
  if (!png_image_finish_read(&pi, nullptr, bytes.data(), 0, nullptr))
    throw Error(path, "", std::string("corrupt PNG: ") + pi.message);
  Image img = make_image(pi.width, pi.height);
  for (size_t i = 0; i < bytes.size(); ++i) img.rgba[i] = bytes[i] / 255.0f;
  return img;
}

void write_exact_image(const std::string& path, const Image& img) {
  check_size(path, img.width, img.height);
  const size_t floats = size_t{img.width} * img.height * 4;
  if (img.rgba.size() != floats)
    throw Error(path, "", "image buffer holds " + std::to_string(img.rgba.size()) + " floats, not width*height*4");
  std::string out(kExactHeaderBytes + floats * 4, '\0');
  std::memcpy(out.data(), kExactMagic, 5);
  out[5] = static_cast<char>(kExactVersion);
  put_u32(out, 8, img.width);
  put_u32(out, 12, img.height);
  put_u32(out, 16, 4);
  for (size_t i = 0; i < floats; ++i) put_u32(out, kExactHeaderBytes + 4 * i, std::bit_cast<uint32_t>(img.rgba[i]));
  const auto* px = reinterpret_cast<const Bytef*>(out.data() + kExactHeaderBytes);
  uLong crc = crc32(0L, Z_NULL, 0);
  for (size_t done = 0; done < floats * 4;) {  // crc32 takes a uInt length
    const size_t n = std::min<size_t>(floats * 4 - done, 1u << 30);
    crc = crc32(crc, px + done, static_cast<uInt>(n));
    done += n;
  }
  put_u32(out, 20, static_cast<uint32_t>(crc));
  write_file_atomically(path, out);
}

Image read_exact_image(const std::string& path) {
  const std::string data = read_file_bytes(path);
  if (data.size() < kExactHeaderBytes)
    throw Error(path, "header", "truncated: " + std::to_string(data.size()) + " bytes, an exact image header needs 24");
  if (std::memcmp(data.data(), kExactMagic, 5) != 0) throw Error(path, "byte 0", "not an exact image (magic is not VMIMG)");
  if (static_cast<uint8_t>(data[5]) != kExactVersion)
    throw Error(path, "byte 5 (version)", "unknown version " + std::to_string(static_cast<uint8_t>(data[5])) + " (this reader knows 1)");
  const uint32_t width = get_u32(data, 8), height = get_u32(data, 12), channels = get_u32(data, 16);
  if (channels != 4) throw Error(path, "byte 16 (channels)", std::to_string(channels) + " channels, expected 4");
  check_size(path, width, height);
  const uint64_t want = kExactHeaderBytes + uint64_t{width} * height * 16;
  if (data.size() != want)
    throw Error(path, "byte " + std::to_string(std::min<uint64_t>(data.size(), want)),
                std::string(data.size() < want ? "truncated" : "trailing bytes") + ": " + std::to_string(width) + "x" +
                    std::to_string(height) + " needs " + std::to_string(want) + " bytes, the file has " +
                    std::to_string(data.size()));
  const auto* px = reinterpret_cast<const Bytef*>(data.data() + kExactHeaderBytes);
  uLong crc = crc32(0L, Z_NULL, 0);
  for (size_t done = 0; done < want - kExactHeaderBytes;) {
    const size_t n = std::min<size_t>(want - kExactHeaderBytes - done, 1u << 30);
    crc = crc32(crc, px + done, static_cast<uInt>(n));
    done += n;
  }
  if (static_cast<uint32_t>(crc) != get_u32(data, 20)) throw Error(path, "pixel data", "checksum mismatch (file corrupted)");
  Image img = make_image(width, height);
  for (size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = std::bit_cast<float>(get_u32(data, kExactHeaderBytes + 4 * i));
  return img;
}

ImageDiff compare_images(const Image& reference, const Image& test) {
  if (reference.width != test.width || reference.height != test.height)
    throw Error("", "compare images",
                "sizes differ: " + std::to_string(reference.width) + "x" + std::to_string(reference.height) + " vs " +
                    std::to_string(test.width) + "x" + std::to_string(test.height));
  const size_t pixels = size_t{reference.width} * reference.height;
  if (reference.rgba.size() != pixels * 4 || test.rgba.size() != pixels * 4)
    throw Error("", "compare images", "image buffer does not hold width*height*4 floats");
  ImageDiff d;
  d.pixels = pixels;
  double sum_sq = 0;
  for (size_t p = 0; p < pixels; ++p) {
    bool differs = false;
    for (int c = 0; c < 4; ++c) {
      const float a = reference.rgba[p * 4 + c], b = test.rgba[p * 4 + c];
      if (std::bit_cast<uint32_t>(a) == std::bit_cast<uint32_t>(b)) continue;
      differs = true;
      double e = std::fabs(double{a} - double{b});
      if (!std::isfinite(e)) e = 1;  // a NaN or Inf counts as the largest error in [0,1]
      sum_sq += e * e;
      d.max_abs_error = std::max(d.max_abs_error, e);
    }
    d.differing_pixels += differs;
  }
  // Signal peak is 1 (values in [0,1]). Bit-different but numerically equal values (-0 vs +0) add no error.
  const double mse = sum_sq / (double(pixels) * 4);
  d.psnr_db = mse > 0 ? 10 * std::log10(1.0 / mse) : std::numeric_limits<double>::infinity();
  return d;
}

std::string frame_file_path(const std::string& dir, uint32_t frame, const char* ext) {
  char name[64];
  std::snprintf(name, sizeof name, "frame_%05u.%s", frame, ext);
  return (std::filesystem::path(dir) / name).string();
}

}  // namespace volmem
