// Small synthetic scenes for the reference and fidelity tests: a camera (parallel or perspective)
// looking at a box volume, sampled slice by slice (planes perpendicular to the view direction, equal
// spacing), scanline by scanline, with exact fixed-point arithmetic progressions per scanline. The
// frames go through formats' FrameBuilder and TraceWriter, so the traces are ordinary traces.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "trace_model.h"

namespace volmem::testscene {

struct SyntheticCamera {
  bool perspective = true;
  double eye[3] = {0, 0, 0};      // voxel coordinates (parallel: centre of the image plane)
  double look_at[3] = {0, 0, 0};
  double up[3] = {0, 1, 0};
  double fov_deg = 40;             // perspective: full vertical field of view
  double half_width = 20;          // parallel: half width of the view, voxels
  uint32_t width = 32, height = 32;
  double slice_spacing = 1.0;
  double near = 0.5;               // perspective: first slice depth at least this
  double far = 1e30;               // last slice depth at most this (a walk-through sees only so far)
};

// The camera path kinds the fidelity tests run.
enum class PathKind { kOrbit, kFlyThrough, kWalkThrough };

// Frames of a path around/through a cube volume of edge `dim`: orbit (outside, circling), fly-through
// (from outside into the volume), walk-through (inside, moving along a corridor).
std::vector<SyntheticCamera> make_path(PathKind kind, bool perspective, uint32_t dim, uint32_t frames,
                                       uint32_t image);

// The scenes the engine is checked on (against the reference simulator, and the fidelity levels'
// error bounds): every path kind, perspective and parallel; the walk-through is inside the volume,
// perspective only.
struct SceneCase {
  std::string name;
  PathKind kind;
  bool perspective;
};
const std::vector<SceneCase>& scene_cases();

FrameTrace synthetic_frame(uint32_t frame, const uint32_t dims[3], uint32_t subcube_edge,
                           const SyntheticCamera& camera);

// Writes a trace (sub-cube and voxel streams, no images) for the volume spec (a procedural spec such
// as "marschner-lobb:size=32") with one frame per camera. Returns the total sample count.
uint64_t write_synthetic_trace(const std::string& path, const std::string& volume_spec, const uint32_t dims[3],
                               uint32_t subcube_edge, const std::vector<SyntheticCamera>& cameras);

// Copies the trace at `from` to `to` with what tracegen records beside the streams since format 1.2: each
// frame's FRAME_INFO summary (segment_rows 0) and Need lists.
void copy_as_recorded(const std::string& from, const std::string& to);

}  // namespace volmem::testscene
