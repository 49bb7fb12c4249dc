// Public API of the replay library: run a trace through a configured memory system (MODEL.md) and
// produce a report (formats/report.proto). The replay CLI, analysis and the tests all go through this.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "frame_range.h"
#include "memory.pb.h"
#include "report.pb.h"
#include "trace_io.h"
#include "volume.h"

namespace volmem::replay {

enum class Fidelity { kData, kTiming, kSubcube, kAnalytic };
const char* fidelity_name(Fidelity f);
Fidelity parse_fidelity(const std::string& s);  // throws volmem::Error listing the valid names

struct Progress {
  uint32_t frames_done = 0, frames_total = 0;
  uint64_t samples_done = 0, samples_total = 0;
  double elapsed_seconds = 0;
};

struct ReplayOptions {
  Fidelity fidelity = Fidelity::kTiming;
  FrameRange frames;                     // --frames; a range beyond the trace is refused (resolve_frame_range)
  unsigned threads = 0;                  // threads in all (frames in parallel, and at the timing and data levels a
                                         // sample-generator thread per frame: MODEL.md §10.2); 0 = all cores
  enum class Ahead { kAuto, kOff, kOn };
  Ahead generate_ahead = Ahead::kAuto;   // timing and data levels: the generator thread as the thread plan decides, or
                                         // forced off / on (tests hold the report equal either way)
  std::string image_dir;                 // data fidelity: write replayed frames (PNG + exact form) here
  const VolumeSource* volume = nullptr;  // data fidelity: voxel source; null = open volume_spec or the header's
  std::string volume_spec;               // data fidelity: open this spec instead of the trace header's (replay run
                                         // --volume: a moved file); still checked against the recorded content hash
  uint64_t volume_copy_voxels = uint64_t{1} << 27;  // data fidelity: a volume of at most this many voxels
                                         // (512^3) is copied once for all frames, a larger one is read per
                                         // sub-cube as frames need it (MODEL.md §10.3); same image either way
  bool profile = false;                  // per-work-unit entries in each frame's FrameStats.profile (not analytic)
  bool exact_data_values = false;        // data fidelity: every sample's values through the post-cache model, also
                                         // where no read was wrong (the volume's voxels then; tests hold the image
                                         // equal either way, MODEL.md §10.3)
  bool allow_volume_mismatch = false;    // data fidelity: replay a volume whose content hash differs from the
                                         // recorded one (said in the report's volume_identity) instead of refusing
  std::function<void(const Progress&)> progress;  // called from the coordinating thread, may be empty
};

// Loads a memory config and applies "--set" overrides in order, then validates it. `path` is a
// text-format file, or a built-in preset's name ("paper": configs/memory/paper.pbtxt, embedded at build
// time); an existing file or anything with a '/' or ".pbtxt" is read as a file. Errors name the file,
// line and field (or the override); an unknown name lists the presets.
pb::MemoryConfig load_memory_config(const std::string& path, const std::vector<std::string>& overrides);

// The built-in memory presets' names (configs/memory/*.pbtxt stems), sorted.
std::vector<std::string> memory_preset_names();

// The overrides of --set-file F.pbtxt (each a partial MemoryConfig in text format, read_override_file in
// text_config.h) followed by the --set assignments: the list load_memory_config applies in order, so a
// --set on the command line wins over a --set-file, and a later file over an earlier one.
std::vector<std::string> with_set_files(const std::vector<std::string>& set_files, const std::vector<std::string>& sets);

// Checks ranges and combinations (n even and >= 2, banks >= 2, bank holds at least one sub-cube,
// clock > 0, ...). Throws volmem::Error naming `source` and the field.
void validate_memory_config(const pb::MemoryConfig& config, const std::string& source);

// Replays the trace. Refuses (volmem::Error) a trace whose sub-cube edge or volume disagrees with the
// config, or whose access-stream hash does not match its decode.
pb::ReplayReport run_replay(const TraceReader& trace, const pb::MemoryConfig& config,
                            const ReplayOptions& options);

// A report's totals, one frame at a time: counts, stall cycles and frame time summed, max_unit_reads
// the largest (frame and fps are the caller's: they are not sums).
void add_frame_stats(pb::FrameStats* total, const pb::FrameStats& frame);

// SRAM cost of a configuration for a volume of the given dimensions (DESIGN §2.4); slice_rows as for
// effective_bank_size_voxels.
pb::SramCost sram_cost(const pb::MemoryConfig& config, const uint32_t dims[3], uint32_t slice_rows = 0);

// segment_rows as replayed on a trace whose tallest slice has slice_rows scanlines (0 = not known): a
// segment at least that tall holds every row of its slice, so the work units are the slices (0,
// MODEL.md §1); otherwise segment_rows itself.
uint32_t effective_segment_rows(uint32_t segment_rows, uint32_t slice_rows);

// Bank size actually used: cache.bank_size_voxels, or the analytic bound when that is 0 (MODEL.md §4),
// for the segments effective_segment_rows(segment_rows, slice_rows) leaves (slice_rows: scanlines of the
// trace's tallest slice, 0 = not known: the segment bound as asked).
uint64_t effective_bank_size_voxels(const pb::MemoryConfig& config, const uint32_t dims[3], uint32_t slice_rows = 0);

}  // namespace volmem::replay
