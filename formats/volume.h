// Volumes. Every source is exposed as quantised 16-bit voxels (the machine stores 16-bit voxels,
// DESIGN §2.5): stored = round((v - value_lo) / (value_hi - value_lo) * 65535), clamped. Sources are read a
// box at a time (one virtual call per box, never per voxel), so procedural volumes can be evaluated one
// sub-cube at a time without materialising them.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace volmem {

enum class VoxelType { kUint8, kUint16, kFloat32 };
const char* voxel_type_name(VoxelType t);

struct VolumeInfo {
  uint32_t dims[3] = {0, 0, 0};
  VoxelType source_type = VoxelType::kUint16;
  double value_lo = 0, value_hi = 1;   // source values mapped to 0 and 65535
  double spacing[3] = {1, 1, 1};
  std::string spec;                    // the spec string it was opened from
  bool procedural = false;
  // What the file says about its orientation in space and what volmem does with it (volmem renders
  // the voxel index axes as x, y, z, spacing as above): e.g. "NIfTI qform_code 1 (scanner anatomical),
  // sform_code 0 (unknown): ignored, ...". Empty when the format has none (raw, .den, procedural).
  std::string orientation;
};

class VolumeSource {
 public:
  virtual ~VolumeSource() = default;
  virtual const VolumeInfo& info() const = 0;
  // Writes the quantised voxels of the box [x0,x0+sx) x [y0,y0+sy) x [z0,z0+sz), x fastest, into out
  // (sx*sy*sz values). The box must lie inside the volume. Safe to call from several threads.
  virtual void read_box(uint32_t x0, uint32_t y0, uint32_t z0, uint32_t sx, uint32_t sy, uint32_t sz,
                        uint16_t* out) const = 0;
};

// Opens a volume from a spec:
//   file:PATH[,key=value...]      by extension: .nii .nii.gz .nrrd .nhdr .den .raw
//                                 raw needs dims=XxYxZ,type=uint8|uint16|float32[,endian=little|big]
//                                 a comma in PATH (or a value) is written \, (a backslash before a comma: \\)
//   marschner-lobb:size=N[,fm=6,alpha=0.25]   shepp-logan:size=N   spheres:size=N[,shells=K]
//   (procedural sizes also as dims=XxYxZ)
// Unknown kinds or keys throw volmem::Error listing the valid ones.
std::unique_ptr<VolumeSource> open_volume(const std::string& spec);

// The PATH of a file: spec with its escapes undone ("" for a procedural spec).
std::string volume_spec_file_path(const std::string& spec);
// The spec with a relative file: PATH made absolute against the current directory (keys kept as typed);
// other specs unchanged. Recorded in a trace beside the spec as typed (VolumeRef.resolved_spec), so the
// trace replays from any directory.
std::string resolve_volume_spec(const std::string& spec);

// The key=value list of a spec "kind:key=value,..." (not a file: spec, whose first item is its path):
// commas separate, "\," is a comma inside a value. Shared with camera path specs (orbit:frames=8).
using SpecKeyList = std::vector<std::pair<std::string, std::string>>;
SpecKeyList parse_spec_keys(const std::string& spec);
// Throws Error(spec, "key K", "unknown key for <what> (did you mean ...?); valid keys: ...") unless every
// key is in `valid`, or if one repeats.
void check_spec_keys(const std::string& spec, const SpecKeyList& keys, const std::vector<std::string>& valid,
                     const std::string& what);

// The valid spec kinds and, per kind, the valid keys (for help texts and error messages).
std::string volume_spec_help();

// Reads the whole volume into memory (x fastest). Refuses volumes above max_voxels with a clear error.
std::vector<uint16_t> materialise(const VolumeSource& v, uint64_t max_voxels = uint64_t{1} << 31);

// The content identity recorded in a trace (VolumeRef.content_hash) and checked when replay opens the
// volume again. A file volume: XXH3-64 of its quantised 16-bit voxels as read_box returns them, little-
// endian, x fastest, streamed a z-slab at a time (about 0.1 s for 512^3). A procedural volume: XXH3-64
// of the canonical text "procedural\n<spec>\ndims=XxYxZ\nlo=<lo>\nhi=<hi>\n" (its samples are a function
// of the spec; hashing them would cost an evaluation of every voxel). Never 0 (0 = not computed).
uint64_t volume_content_hash(const VolumeSource& v);

// The quantisation rule above: round((v - lo) / (hi - lo) * 65535), clamped to [0, 65535];
// NaN maps to 0, +-Inf clamp to 65535 / 0. Needs hi > lo.
uint16_t quantise_value(double v, double lo, double hi);

// Procedural sources (open_volume returns one for marschner-lobb, shepp-logan, spheres) also give the
// analytic value before quantisation; read_box returns exactly quantise_value(value(x,y,z), lo, hi).
// Voxel i of an axis with N voxels sits at -1 + 2i/(N-1) on [-1,1] (0 when N = 1).
class ProceduralVolume : public VolumeSource {
 public:
  virtual double value(uint32_t x, uint32_t y, uint32_t z) const = 0;
};

// The analytic signals on [-1,1]^3 (used by the procedural sources; exposed for tests and references).
// Marschner & Lobb 1994: (1 - sin(pi z/2) + alpha (1 + rho(r))) / (2 (1 + alpha)),
// rho(r) = cos(2 pi fm cos(pi r / 2)), r = sqrt(x^2 + y^2); range [0, 1].
double marschner_lobb(double x, double y, double z, double fm = 6, double alpha = 0.25);
// 3D Shepp-Logan head (10 ellipsoids, Kak & Slaney geometry, Toft's high-contrast intensities), in [0, 1].
double shepp_logan_3d(double x, double y, double z);
// Concentric shells: radius r = |p| split into `shells` rings of width 1/shells; even rings (from the
// centre) have density 1, odd rings 0.3; outside the unit sphere 0.
double spheres_phantom(double x, double y, double z, uint32_t shells);

}  // namespace volmem
