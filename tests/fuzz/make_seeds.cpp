// Writes the seed corpora of the volume fuzz targets (fuzz_volume.cpp) from volmem's own writers:
// small volumes of every sample type, byte order and encoding each reader accepts; and a small trace of
// the current format with what tracegen records beside the streams (FRAME_INFO summary, Need lists),
// which the shipped CI trace (format 1.0) lacks.
//   make_seeds OUT_DIR    creates OUT_DIR/volume_{raw,nrrd,nifti,den}/ and OUT_DIR/trace_reader/
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "frame_summary.h"
#include "need_lists.h"
#include "status.h"
#include "trace_builder.h"
#include "trace_io.h"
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

// Two frames of a 16^3 volume, two slices of two short rows each, with summary and Need lists.
void write_trace_seed(const std::string& path) {
  const uint32_t dims[3] = {16, 16, 16};
  volmem::pb::TraceHeader h;
  h.mutable_volume()->set_dim_x(16);
  h.mutable_volume()->set_dim_y(16);
  h.mutable_volume()->set_dim_z(16);
  h.mutable_renderer()->set_subcube_edge(4);
  h.add_levels("subcube");
  h.add_levels("voxel");
  h.set_frame_count(2);
  volmem::TraceWriter w(path, h);
  for (uint32_t f = 0; f < 2; ++f) {
    volmem::FrameBuilder b(f, dims, 4);
    for (uint32_t slice = 0; slice < 2; ++slice)
      for (uint32_t v = 0; v < 2; ++v)
        for (int64_t c = 0; c < 5; ++c)
          b.add_sample(slice, v, c, (1 + 2 * c + f) * volmem::kFixedOne, (3 + 4 * int64_t(v)) * volmem::kFixedOne,
                       (2 + 5 * int64_t(slice)) * volmem::kFixedOne);
    volmem::FrameTrace t = b.finish();
    *t.info.mutable_summary() = volmem::compute_frame_summary(t, 0);
    volmem::compute_need_lists(t);
    w.add_frame(t, nullptr);
  }
  w.finish();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_seeds OUT_DIR\n");
    return 2;
  }
  const std::string out = argv[1];
  try {
    for (const char* d : {"", "/volume_raw", "/volume_nrrd", "/volume_nifti", "/volume_den", "/trace_reader"})
      ::mkdir((out + d).c_str(), 0755);
    write_trace_seed(out + "/trace_reader/need_lists.trace");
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
