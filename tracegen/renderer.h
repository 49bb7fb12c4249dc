// The image-space slice renderer (DESIGN §2.1) and its access recorder. One frame: slices front to back
// at equal spacing, scanline rows in order within a slice, per row the exact fixed-point DDA clipped to
// the volume in integers; early ray termination and space leaping cut the row into runs. The samples it
// takes are exactly the samples it records: the voxel stream (p0, step, runs per row) and the sub-cube
// stream (per row, the sub-cubes the samples' 2x2x2 neighbourhoods reach, in first-touch order) both
// come out of the same loop that shades and composites.
//
// Threads: rows are split into chunks of kRowChunk. Without shadows each chunk goes through all the
// slices at once (a band of the volume, whose bricks stay in the cache), chunks handed to whichever
// thread is free; with shadows the frame goes slice by slice (row chunk j of each slice on thread
// j % threads, a barrier after each slice advances the light buffer). Either way every grid pixel's
// samples are composited by one thread in slice order, and the rows are merged into render order
// (slice, then v) at the end of the frame, so the image and the trace are the same for any thread count.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>

#include "bricked_volume.h"
#include "geometry.h"
#include "image.h"
#include "render_core.h"
#include "trace.pb.h"
#include "trace_model.h"

namespace volmem::tracegen {

inline constexpr uint32_t kRowChunk = 8;

struct RenderOptions {
  uint32_t threads = 1;
  bool record_subcubes = true;  // build the sub-cube stream (rows, first touches)
  bool record_voxels = true;    // mark the frame as carrying the voxel stream
  // Shade and composite (the image). false: no voxel is read and nothing is shaded unless early ray
  // termination needs the opacities; the streams are the same, the image is left empty.
  bool shade = true;
  // Called from one thread at a time with (work done, work total, samples so far in the frame): row
  // chunks done of the frame's chunks, or with shadows slices done of its slices.
  std::function<void(uint32_t, uint32_t, uint64_t)> progress;
  // Called once the frame's samples are rendered, before its rows are merged into the frame's vectors:
  // the last moment to recycle() a previous frame, whose buffers the merge then reuses (the recorder
  // finishes writing the previous frame here, so one set of frame buffers serves every frame).
  std::function<void()> before_merge;
};

struct RenderedFrame {
  FrameGeometry geometry;
  FrameTrace trace;   // info (frame, camera, geometry, counts; hashes filled by the caller), rows, touches, runs
  Image image;        // premultiplied RGBA, no background (empty when nothing was shaded)
};

struct RenderScratch;  // per-thread row buffers, kept between frames (renderer.cpp)

// Not reentrant: one render() at a time per renderer (it reuses its scratch buffers).
class FrameRenderer {
 public:
  // The header parts describe the scene; volume_ref must match the bricked volume. Throws on bad input.
  FrameRenderer(const BrickedVolume& volume, const pb::TraceHeader& header);
  ~FrameRenderer();
  RenderedFrame render(uint32_t frame, const pb::Camera& camera, const RenderOptions& options) const;
  // Gives a frame's buffers back once the caller is done with it: the next render()'s merge reuses their
  // capacity instead of fresh pages (a 512^3 frame's streams are ~1 GB; fresh memory costs the kernel a
  // page fault and a page clear per 4 KiB). Call it before that merge (RenderOptions::before_merge) to
  // have it reused by the very next frame.
  void recycle(RenderedFrame&& frame) const;

 private:
  const BrickedVolume& volume_;
  pb::TraceHeader header_;
  std::vector<uint32_t> subcube_of_[3];  // voxel coordinate -> sub-cube coordinate
  uint32_t subcube_grid_[3];
  mutable std::unique_ptr<RenderScratch> scratch_;
};

// Fills FrameInfo.subcube_hash / voxel_hash with the container's hash functions.
void fill_hashes(FrameTrace* t);

}  // namespace volmem::tracegen
