// Volume file writers (volume_write.h). Hand-written rather than through teem/niftilib so that the
// readers' tests check the libraries against an independent encoder of each format.
#include <zlib.h>

#include <bit>
#include <cstring>

#include "json_io.h"
#include "status.h"
#include "volume_write.h"

namespace volmem {

namespace {

size_t type_bytes(VoxelType t) { return t == VoxelType::kUint8 ? 1 : t == VoxelType::kUint16 ? 2 : 4; }

uint64_t count(const uint32_t dims[3]) { return uint64_t{dims[0]} * dims[1] * dims[2]; }

// The samples as bytes in the requested byte order.
std::string sample_bytes(const uint32_t dims[3], VoxelType type, const void* data, bool big_endian) {
  const size_t w = type_bytes(type);
  std::string out(static_cast<const char*>(data), count(dims) * w);
  if (w > 1 && big_endian != (std::endian::native == std::endian::big))
    for (size_t i = 0; i < out.size(); i += w)
      for (size_t j = 0; j < w / 2; ++j) std::swap(out[i + j], out[i + w - 1 - j]);
  return out;
}

void put(std::string& s, size_t off, const void* v, size_t n, bool big_endian) {
  std::memcpy(&s[off], v, n);
  if (big_endian != (std::endian::native == std::endian::big))
    for (size_t j = 0; j < n / 2; ++j) std::swap(s[off + j], s[off + n - 1 - j]);
}
void put_i16(std::string& s, size_t off, int16_t v, bool be) { put(s, off, &v, 2, be); }
void put_i32(std::string& s, size_t off, int32_t v, bool be) { put(s, off, &v, 4, be); }
void put_f32(std::string& s, size_t off, float v, bool be) { put(s, off, &v, 4, be); }

std::string spacing_or_one(const double* spacing, int a) { return std::to_string(spacing ? spacing[a] : 1.0); }

}  // namespace

std::string gzip_bytes(const std::string& bytes) {
  z_stream zs;
  std::memset(&zs, 0, sizeof zs);
  if (deflateInit2(&zs, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw Error("", "gzip", "deflateInit2 failed");
  std::string out(deflateBound(&zs, bytes.size()) + 64, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  zs.avail_in = static_cast<uInt>(bytes.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  if (rc != Z_STREAM_END) throw Error("", "gzip", "deflate did not finish");
  return out;
}

void write_raw_volume(const std::string& path, const uint32_t dims[3], VoxelType type, const void* data,
                      bool big_endian, uint64_t header_bytes) {
  write_file_atomically(path, std::string(header_bytes, '\0') + sample_bytes(dims, type, data, big_endian));
}

void write_nrrd_volume(const std::string& path, const uint32_t dims[3], VoxelType type, const void* data,
                       bool gzip, const double* spacing) {
  const char* type_name = type == VoxelType::kUint8 ? "uchar" : type == VoxelType::kUint16 ? "ushort" : "float";
  std::string header = std::string("NRRD0004\n# written by volmem\ntype: ") + type_name +
                       "\ndimension: 3\nsizes: " + std::to_string(dims[0]) + " " + std::to_string(dims[1]) + " " +
                       std::to_string(dims[2]) + "\nspacings: " + spacing_or_one(spacing, 0) + " " +
                       spacing_or_one(spacing, 1) + " " + spacing_or_one(spacing, 2) +
                       "\nendian: little\nencoding: " + (gzip ? "gzip" : "raw") + "\n\n";
  const std::string payload = sample_bytes(dims, type, data, false);
  write_file_atomically(path, header + (gzip ? gzip_bytes(payload) : payload));
}

void write_nifti_volume(const std::string& path, const uint32_t dims[3], VoxelType type, const void* data,
                        const double* spacing, bool big_endian) {
  std::string h(352, '\0');  // 348-byte header + 4-byte (empty) extension flag
  const bool be = big_endian;
  put_i32(h, 0, 348, be);
  put_i16(h, 40, 3, be);
  for (int a = 0; a < 3; ++a) put_i16(h, 42 + 2 * a, static_cast<int16_t>(dims[a]), be);
  for (int a = 3; a < 7; ++a) put_i16(h, 42 + 2 * a, 1, be);
  const int16_t datatype = type == VoxelType::kUint8 ? 2 : type == VoxelType::kUint16 ? 512 : 16;
  put_i16(h, 70, datatype, be);
  put_i16(h, 72, static_cast<int16_t>(8 * type_bytes(type)), be);
  put_f32(h, 76, 1, be);  // qfac
  for (int a = 0; a < 3; ++a) put_f32(h, 80 + 4 * a, static_cast<float>(spacing ? spacing[a] : 1.0), be);
  put_f32(h, 108, 352, be);  // vox_offset
  put_f32(h, 112, 0, be);    // scl_slope 0: no scaling
  std::memcpy(&h[344], "n+1\0", 4);
  std::string file = h + sample_bytes(dims, type, data, big_endian);
  const bool gz = path.size() > 3 && path.compare(path.size() - 3, 3, ".gz") == 0;
  write_file_atomically(path, gz ? gzip_bytes(file) : file);
}

void write_den_volume(const std::string& path, const uint32_t dims[3], const uint8_t* data, bool big_endian) {
  std::string h(62, '\0');
  const bool be = big_endian;
  put_i16(h, 0, 1, be);  // map_version
  // orig, extr and map blocks each hold min (0), max (len - 1) and len
  for (int block = 0; block < 3; ++block)
    for (int a = 0; a < 3; ++a) {
      put_i16(h, 2 + 18 * block + 2 * a, 0, be);
      put_i16(h, 2 + 18 * block + 6 + 2 * a, static_cast<int16_t>(dims[a] - 1), be);
      put_i16(h, 2 + 18 * block + 12 + 2 * a, static_cast<int16_t>(dims[a]), be);
    }
  put_i16(h, 56, 0, be);  // map_warps
  put_i32(h, 58, static_cast<int32_t>(count(dims)), be);
  write_file_atomically(path, h + std::string(reinterpret_cast<const char*>(data), count(dims)));
}

}  // namespace volmem
