// Frame geometry of the image-space slice renderer (DESIGN §2.1): the slice stack perpendicular to the
// main viewing direction, clipped to the volume and the near plane, the supersampled resample grid that
// keeps the rearmost slice's sample spacing within max_rear_spacing, and the exact fixed-point DDA of
// every scanline row.
//
// Coordinate systems:
//   index  voxel indices; voxel (i,j,k) sits at index position (i,j,k); fixed-point sample positions are
//          index positions times 2^kFracBits.
//   world  index * rel, rel[a] = spacing[a] / min(spacing): "world voxels" (equal to index for isotropic
//          volumes). Slice spacing, sample spacing and SliceGeometry are in world units.
//   normalised  scene.proto's camera coordinates: world - centre, scaled so the longest axis spans [-1,1].
#pragma once
#include <cstdint>

#include "scene.pb.h"
#include "trace.pb.h"
#include "volume.h"

namespace volmem::tracegen {

struct FrameGeometry {
  pb::SliceGeometry slice;          // what goes into FrameInfo (world units)
  uint32_t dims[3] = {0, 0, 0};
  double rel[3] = {1, 1, 1};        // world units per index step
  double eye[3], dir[3], u[3], v[3];  // world: eye, main viewing direction, image right, image up
  double first_depth = 0, spacing = 1;
  uint32_t slices = 0, grid_w = 0, grid_h = 0, k = 1;
  bool perspective = true;
  double tan_x = 0, tan_y = 0, half_w = 0, half_h = 0;

  // Exact DDA of row v of slice s: index-space fixed-point position of column 0 and per-column step,
  // each computed in double and rounded once.
  void row_dda(uint32_t s, uint32_t v, int64_t p0[3], int64_t step[3]) const;
};

// Limits that keep a frame's resample grid within memory.
inline constexpr uint32_t kMaxSupersample = 64;
inline constexpr uint32_t kMaxGridEdge = 32768;

// settings.framing selects FIT (the whole volume in view, supersampled k x k to meet max_rear_spacing)
// or PAPER (the paper's image data set: N slices of N x N samples at one voxel spacing centred on the
// volume, rear slice at spacing 1 under perspective, k = 1; needs an N x N image, see paper_edge).
// Throws volmem::Error naming the camera field for degenerate cameras (eye on the look-at point, up
// parallel to the view direction) or impossible settings.
FrameGeometry compute_geometry(const VolumeInfo& volume, const pb::Camera& camera,
                               const pb::RendererSettings& settings);

// The edge N of the PAPER framing's image data set (N^3 samples, image N x N): the number of samples at
// one world voxel spacing along the volume's longest axis, round(longest world extent) + 1; for an
// isotropic volume its largest dimension (the volume edge of a cube).
uint32_t paper_edge(const VolumeInfo& volume);

// Normalised -> world conversion for a volume (used by tests and the geometry).
void normalised_to_world(const VolumeInfo& volume, const double n[3], double w[3]);

// The columns c in [0, grid_w) with 0 <= p0 + c*step < (dim-1) * 2^kFracBits on all three axes, solved
// exactly in integers: [lo, hi). Returns false (lo = hi = 0) if there are none.
bool active_columns(const int64_t p0[3], const int64_t step[3], const uint32_t dims[3], uint32_t grid_w,
                    uint32_t* lo, uint32_t* hi);

}  // namespace volmem::tracegen
