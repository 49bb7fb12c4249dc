// A recording session: open the volume, resolve the camera path and the transfer function, render every
// frame, write the trace (temporary name, renamed on success) and/or the frames as PNG.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "trace.pb.h"
#include "volume.h"

namespace volmem::tracegen {

// Render threads when not given: the machine's cores (at most 8); the trace does not depend on it.
uint32_t default_threads();

struct RecordRequest {
  std::string volume_spec;
  std::string path_spec;
  std::string transfer_spec;     // file or preset; empty: the volume's default preset
  std::string out;               // trace file; empty: do not write a trace
  std::string png_dir;           // frames as PNG (frame_00000.png ..., frame_file_path); empty: none
  uint32_t width = 256, height = 256;
  // true: width/height were not asked for (no --image); the PAPER framing then uses its N x N, FIT
  // keeps width x height. false: PAPER refuses a width x height other than N x N.
  bool image_from_framing = false;
  // --framing: overrides the camera path's framing field; unset: the path's (default FIT).
  std::optional<pb::RendererSettings::Framing> framing;
  uint32_t subcube_edge = 4;
  uint32_t threads = default_threads();
  bool record_subcubes = true, record_voxels = true;
  // Store each frame's reference image in the trace. false (--no-image): frames carry no image and,
  // unless early termination needs opacities (or --png-dir the frames), nothing is shaded at all.
  bool reference_image = true;
  bool early_termination = false;
  double termination_alpha = 0.98;
  bool space_leaping = false;
  bool shadows = false;
  double slice_spacing = 1.0;
  double max_rear_spacing = 1.0;
  bool quiet = false;
  // segment_rows values whose FRAME_INFO summary is recorded besides the slices' (FrameInfo
  // segment_summaries; values at least the slice grid's height are skipped: their units are the slices).
  // Default none: a cut of a 512^3 frame into 128-row segments adds ~2,000 units to FRAME_INFO.
  std::vector<uint32_t> segment_summaries;
};

// The embedded default scene (scripts/demo.sh): a 128^3 Marschner-Lobb volume, an 8-frame orbit, 320x320.
RecordRequest default_scene();

struct RecordSummary {
  uint32_t frames = 0;
  uint64_t samples = 0;
  uint64_t touches = 0;
  double seconds = 0;
};

// Builds the trace header for a request and an opened volume (tests use it too).
pb::TraceHeader make_header(const RecordRequest& req, const VolumeInfo& volume);

// Parses "subcube,voxel" into the request's level flags; throws volmem::Error on unknown levels.
void parse_levels(const std::string& levels, RecordRequest* req);

// Runs the session. Throws volmem::Error on bad input; a failed recording leaves no trace file behind.
RecordSummary run_recording(const RecordRequest& req);

}  // namespace volmem::tracegen
