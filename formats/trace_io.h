// The trace container (FORMAT.md): a header chunk, per frame a FRAME_INFO, SUBCUBE, VOXEL and IMAGE
// chunk, and a trailing INDEX chunk plus footer. Each chunk is zstd-compressed and checksummed.
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "image.h"
#include "trace.pb.h"
#include "trace_model.h"

namespace volmem {

class NeedListsScratch;  // need_lists.h

enum class ChunkKind : uint8_t {
  kHeader = 1,
  kFrameInfo = 2,
  kSubcube = 3,
  kVoxel = 4,
  kImage = 5,
  kIndex = 6,
};
inline constexpr int kChunkKinds = 7;  // array size for per-kind counters (index 0 unused)
const char* chunk_kind_name(ChunkKind k);

inline constexpr uint32_t kFormatMajor = 1;
inline constexpr uint32_t kFormatMinor = 2;  // 1.1: FrameInfo.summary; 1.2: Need lists (FORMAT.md §3)

// Writes a trace by the output-path rules of output_file.h: a regular file (or a symlink's target) to
// "<path>.tmp.<pid>", renamed to path in finish(); a FIFO, device or socket directly; "-" to stdout.
// Destroying a writer that was not finished removes the temporary file, so a failed or interrupted
// recording never leaves a file that looks complete under the final name.
class TraceWriter {
 public:
  TraceWriter(std::string path, const pb::TraceHeader& header);
  ~TraceWriter();
  TraceWriter(const TraceWriter&) = delete;
  TraceWriter& operator=(const TraceWriter&) = delete;

  // Frames must be added in order 0, 1, 2, ... The frame's info().frame must equal its position.
  // Streams absent from the frame (has_subcubes/has_voxels false) are not written; reference may be null.
  // need_lists: where the frame's Need lists (if any) come from. kGiven: they are checked as a reader
  // checks them (validate_need_lists), so a trace the reader would refuse is never written.
  // kComputed: the caller filled them (and the FRAME_INFO summary, from the same pass) with
  // compute_need_lists from this frame's own sub-cube stream, which satisfies those checks by
  // construction; they are checked in
  // debug builds only (a reader checks them again on every read, tests/formats/need_lists_test.cpp).
  enum class NeedListsFrom { kGiven, kComputed };
  void add_frame(const FrameTrace& frame, const Image* reference, NeedListsFrom need_lists = NeedListsFrom::kGiven);
  // add_frame for a recorder: the writer computes the frame's Need lists and FRAME_INFO summary itself
  // (compute_need_lists, as kComputed) and the segment cuts of segment_rows that cut its slices
  // (compute_frame_summary, segments_cut_slices), on a second thread while it hashes and encodes the
  // streams; the lists go straight into their wire form (compute_encoded_need_lists: the frame's
  // entries are never held at once, frame.need stays as it is), the summaries into frame.info too. The
  // file's bytes are those of compute_need_lists first and add_frame(frame, reference, kComputed).
  // Nothing is computed for a frame without sub-cubes.
  void add_frame_with_need_lists(FrameTrace& frame, const Image* reference, NeedListsScratch& scratch,
                                 const std::vector<uint32_t>& segment_rows);
  void finish();  // writes the index and footer, fsyncs, renames; throws volmem::Error on I/O failure

  struct Impl;
 private:
  std::unique_ptr<Impl> impl_;
};

// Which streams a reader should decode. A reader that asks only for sub-cubes never reads or
// decompresses voxel or image chunks.
struct StreamSelection {
  bool subcubes = true;
  bool voxels = true;
};

// Counters of what a reader did, to prove seeking and selective decoding (tests use them).
struct ReadCounters {
  std::atomic<uint64_t> bytes_read{0};
  std::array<std::atomic<uint64_t>, kChunkKinds> chunks_read{};
  std::array<std::atomic<uint64_t>, kChunkKinds> chunks_decompressed{};
  std::atomic<uint64_t> need_lists_decompressed{0};  // read_frame_need_lists (FORMAT.md §5 "Need lists")
};

// One chunk as listed by the index (or by the recovery scan).
struct ChunkLocation {
  ChunkKind kind;
  uint32_t frame;          // 0xffffffff for header/index
  uint64_t offset;         // of the chunk header
  uint64_t stored_bytes;   // payload bytes on disk (compressed)
  uint64_t raw_bytes;      // payload bytes after decompression
  uint32_t ordinal = 0;    // chunk number k in the file (0 = header chunk); errors name it
};

// Byte layout constants of FORMAT.md (tests and foreign readers use them).
inline constexpr size_t kFileHeaderBytes = 16;
inline constexpr size_t kChunkHeaderBytes = 48;
inline constexpr size_t kFooterBytes = 32;
inline constexpr uint32_t kNoFrame = 0xffffffffu;  // frame field of HEADER and INDEX chunks

// Opens a trace, checks magic and version, reads the header and the trailing index. A missing or
// damaged index is detected; the reader then rebuilds it by a forward scan and reports that through
// index_recovered() / recovery_note(). Every problem throws volmem::Error whose place reads
// "chunk <k> (frame <f>)". read_frame/read_image may be called concurrently from several threads.
class TraceReader {
 public:
  explicit TraceReader(std::string path);
  ~TraceReader();

  const std::string& path() const;
  const pb::TraceHeader& header() const;
  uint32_t frame_count() const;
  bool index_recovered() const;
  const std::string& recovery_note() const;  // empty unless recovered
  // The check every tool runs before using a trace's frames: a damaged or incomplete trace (its index
  // had to be rebuilt, or the header announces more frames than are present) throws volmem::Error
  // (place "index"), so no report or export silently stands for a different, partial recording.
  void require_intact() const;
  const std::vector<ChunkLocation>& chunks() const;

  pb::FrameInfo read_frame_info(uint32_t frame) const;
  // FRAME_INFO with only the summaries a reader uses parsed (they are most of its bytes: a 512^3
  // frame's 128-row cut is ~2,000 units): `summary` only if with_summary, and of segment_summaries
  // only the cut of height segment_rows in full; every other cut keeps its place and its
  // segment_rows, nothing else (so indices and the recorded heights stay as in the file). Other
  // fields as read_frame_info.
  pb::FrameInfo read_frame_info(uint32_t frame, bool with_summary, uint32_t segment_rows) const;
  // Checks every chunk of `frame` (header against the index, payload checksum) without decompressing
  // or decoding it: for a tool that reads only part of a frame (the analytic level reads the
  // FRAME_INFO summary) and must still refuse a damaged frame. Throws volmem::Error naming the chunk.
  void verify_frame_chunks(uint32_t frame) const;
  // Checks the 48-byte header of every chunk of `frame` (magic, header checksum, payload within the
  // file, agreement with the index) without reading any payload: the framing check of a tool whose
  // work must not grow with the frame's size (the analytic level). A damaged payload of a chunk the
  // tool does not read goes unnoticed; verify_frame_chunks finds it. Throws volmem::Error naming the chunk.
  void verify_frame_chunk_headers(uint32_t frame) const;
  FrameTrace read_frame(uint32_t frame, StreamSelection streams) const;
  // Same, into `out`, reusing its arrays' capacity: a loop that decodes frame after frame into one
  // FrameTrace touches no fresh memory after the first frame (page faults cost as much as decoding).
  void read_frame_into(uint32_t frame, StreamSelection streams, FrameTrace& out) const;
  // The frame's FRAME_INFO and Need lists (format 1.2, FORMAT.md §5 "Need lists") into `out`, without
  // decompressing or decoding any stream: for replay's sub-cube level. Every other chunk of the frame is
  // checked as verify_frame_chunks does (a damaged frame is refused whatever the tool reads of it); the
  // summary and the Need lists are validated (need_lists.h). Returns false, with out.info filled and no
  // Need lists, when the frame's SUBCUBE chunk carries none (a 1.0/1.1 trace, or a writer that left
  // them out); the caller then reads the stream.
  bool read_frame_need_lists(uint32_t frame, FrameTrace& out) const;
  bool has_image(uint32_t frame) const;
  Image read_image(uint32_t frame) const;

  // Validates a decoded frame against the header (sample inside the volume, sub-cube id in range,
  // counts and hashes consistent); read_frame calls it, tools may call it on frames they build.
  void validate(const FrameTrace& frame) const;

  const ReadCounters& counters() const;

  struct Impl;
 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace volmem
