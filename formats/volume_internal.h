// Private to the formats library: pieces shared by volume.cpp (spec parser, in-memory volumes),
// volume_files.cpp (file readers) and procedural.cpp (analytic volumes).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "volume.h"

namespace volmem::detail {

// key=value pairs of a spec, in the order given.
using SpecKeys = std::vector<std::pair<std::string, std::string>>;

// Throws volmem::Error(spec, "key K", ...) unless every key is in `valid` (and none repeats).
void check_keys(const std::string& spec, const SpecKeys& keys, const std::vector<std::string>& valid,
                const std::string& what);
const std::string* find_key(const SpecKeys& keys, const std::string& name);

// Parsers for spec values; errors name the spec and the key.
uint64_t parse_uint(const std::string& spec, const std::string& key, const std::string& text, uint64_t lo,
                    uint64_t hi);
double parse_double(const std::string& spec, const std::string& key, const std::string& text);
// "XxYxZ" (each 1..65535) or, for size=, one number used for all three axes.
void parse_dims(const std::string& spec, const std::string& key, const std::string& text, uint32_t dims[3]);

// A volume held in memory as quantised 16-bit voxels (x fastest).
class MemoryVolume final : public VolumeSource {
 public:
  MemoryVolume(VolumeInfo info, std::vector<uint16_t> voxels);
  const VolumeInfo& info() const override { return info_; }
  void read_box(uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy, uint32_t sz,
                uint16_t* out) const override;

 private:
  VolumeInfo info_;
  std::vector<uint16_t> voxels_;
};

// Throws unless the box lies inside dims (shared by every source).
void check_box(const VolumeInfo& info, uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy,
               uint32_t sz);

// Sample kinds a file may hold; all are converted to the quantised 16-bit form.
enum class SampleKind { kU8, kI8, kU16, kI16, kU32, kI32, kF32, kF64 };
size_t sample_bytes(SampleKind k);

// Quantised voxels plus the source value range (volume.h's rule: uint8 -> 0..255; every other kind ->
// min/max over finite values, hi = lo + 1 for a constant volume).
struct Quantised {
  std::vector<uint16_t> voxels;
  double lo = 0, hi = 1;
};
// data holds n samples of kind k, byte-swapped first when swap is set. Optional affine scaling
// (NIfTI scl_slope/scl_inter) is applied before the range is taken.
Quantised quantise_samples(const void* data, size_t n, SampleKind k, bool swap, double slope = 1,
                           double inter = 0);
VoxelType voxel_type_of(SampleKind k);

// Largest file volume read into memory, in voxels (2^31: 4 GiB as 16-bit voxels).
inline constexpr uint64_t kMaxFileVoxels = uint64_t{1} << 31;

// File opener: path plus the keys after it (format, and for raw files dims/type/endian/header/spacing).
std::unique_ptr<VolumeSource> open_file_volume(const std::string& spec, const std::string& path,
                                               const SpecKeys& keys);
// Procedural opener for kind marschner-lobb / shepp-logan / spheres; nullptr for other kinds.
std::unique_ptr<VolumeSource> open_procedural_volume(const std::string& spec, const std::string& kind,
                                                     const SpecKeys& keys);
// Help lines for the kinds each opener knows.
std::string file_spec_help();
std::string procedural_spec_help();
std::vector<std::string> procedural_kinds();
// One line: "marschner-lobb:... (size, dims, fm, alpha), ..." for error messages.
std::string procedural_kinds_and_keys();

}  // namespace volmem::detail
