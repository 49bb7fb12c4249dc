// Images: float RGBA in memory; PNG for people; an exact binary form (FORMAT.md §Exact image) for
// comparison; and the comparison itself (PSNR, max absolute error, differing pixels).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace volmem {

struct Image {
  uint32_t width = 0, height = 0;
  std::vector<float> rgba;  // width*height*4, row-major, top row first, premultiplied colour, values in [0,1]
  float* pixel(uint32_t x, uint32_t y) { return &rgba[(size_t(y) * width + x) * 4]; }
  const float* pixel(uint32_t x, uint32_t y) const { return &rgba[(size_t(y) * width + x) * 4]; }
};

Image make_image(uint32_t width, uint32_t height);

// PNG (8-bit RGBA, alpha stored as is): written to a temporary name and renamed.
void write_png(const std::string& path, const Image& img);

// DIR/frame_NNNNN.EXT: the one name every tool gives frame K's image file (tracegen --png-dir, replay
// --image-dir), five digits so names sort in frame order up to 99999 frames.
std::string frame_file_path(const std::string& dir, uint32_t frame, const char* ext);
Image read_png(const std::string& path);

// Exact form: bit-exact float32, so two renderings can be compared without quantisation.
void write_exact_image(const std::string& path, const Image& img);
Image read_exact_image(const std::string& path);

struct ImageDiff {
  double psnr_db = 0;          // over RGB+A in [0,1]; +inf when identical (no bit differs)
  double max_abs_error = 0;    // largest channel error, a fraction of full scale (channels in [0,1])
  uint64_t differing_pixels = 0;  // pixels with any channel bit-different
  uint64_t pixels = 0;
};
// Throws volmem::Error if sizes differ.
ImageDiff compare_images(const Image& reference, const Image& test);

}  // namespace volmem
