// Writes the seed corpora of the volume fuzz targets (fuzz_volume.cpp) from volmem's own writers:
// small volumes of every sample type, byte order and encoding each reader accepts.
//   make_seeds OUT_DIR    creates OUT_DIR/volume_{raw,nrrd,nifti,den}/
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "status.h"
#include "volume_write.h"

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void put(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
  if (!out) throw volmem::Error(path, "", "cannot write seed");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds OUT_DIR\n");
    return 2;
  }
  const std::string out = argv[1];
  try {
    for (const char* d : {"", "/volume_raw", "/volume_nrrd", "/volume_nifti", "/volume_den"})
      ::mkdir((out + d).c_str(), 0755);
    const uint32_t dims[3] = {5, 4, 3};
    const size_t n = 5 * 4 * 3;
    std::vector<uint8_t> u8(n);
    std::vector<uint16_t> u16(n);
    std::vector<float> f32(n);
    for (size_t i = 0; i < n; ++i) {
      u8[i] = uint8_t(i * 37);
      u16[i] = uint16_t(i * 1021);
      f32[i] = float(i) * 0.25f - 3.0f;
    }
    const double spacing[3] = {0.5, 1.0, 2.0};
    struct Typed {
      const char* name;
      volmem::VoxelType type;
      const void* data;
    } typed[] = {{"uint8", volmem::VoxelType::kUint8, u8.data()},
                 {"uint16", volmem::VoxelType::kUint16, u16.data()},
                 {"float32", volmem::VoxelType::kFloat32, f32.data()}};
    const std::string tmp = out + "/tmp";
    for (const auto& t : typed) {
      const std::string base = std::string(t.name);
      for (bool big : {false, true}) {
        volmem::write_raw_volume(tmp, dims, t.type, t.data, big, big ? 16 : 0);
        put(out + "/volume_raw/" + base + (big ? "_big_header16" : "_little"),
            std::string("dims=5x4x3,type=") + t.name + ",endian=" + (big ? "big,header=16" : "little") + "\n" + slurp(tmp));
      }
      for (bool gz : {false, true}) {
        volmem::write_nrrd_volume(tmp + ".nrrd", dims, t.type, t.data, gz, spacing);
        put(out + "/volume_nrrd/" + base + (gz ? "_gzip" : "_raw"), slurp(tmp + ".nrrd"));
      }
      for (bool big : {false, true}) {
        volmem::write_nifti_volume(tmp + ".nii", dims, t.type, t.data, spacing, big);
        put(out + "/volume_nifti/" + base + (big ? "_big" : "_little"), slurp(tmp + ".nii"));
      }
      volmem::write_nifti_volume(tmp + ".nii.gz", dims, t.type, t.data, spacing);
      put(out + "/volume_nifti/" + base + "_gz", slurp(tmp + ".nii.gz"));
    }
    for (bool big : {false, true}) {
      volmem::write_den_volume(tmp + ".den", dims, u8.data(), big);
      put(out + "/volume_den/" + std::string(big ? "big" : "little"), slurp(tmp + ".den"));
    }
    for (const char* s : {"", ".nrrd", ".nii", ".nii.gz", ".den"}) std::remove((tmp + s).c_str());
  } catch (const volmem::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}
