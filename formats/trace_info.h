// `tracegen info TRACE [--json]`: a description of a trace file (versions, header fields, frame count,
// chunks per stream with compressed and raw bytes, bytes per sample per stream).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "trace_io.h"

namespace volmem {

// Totals of one chunk kind over the whole file.
struct ChunkKindSummary {
  ChunkKind kind = ChunkKind::kHeader;
  uint64_t chunks = 0;
  uint64_t stored_bytes = 0;   // payload bytes on disk (compressed), chunk headers excluded
  uint64_t raw_bytes = 0;      // payload bytes after decompression
  double stored_bytes_per_sample = 0;  // stored_bytes / total samples (0 when the trace has no samples)
  double raw_bytes_per_sample = 0;
};

struct TraceSummary {
  std::string path;
  uint64_t file_bytes = 0;
  uint32_t format_major = 0, format_minor = 0;  // as recorded in the file header
  uint32_t frame_count = 0;
  uint64_t total_samples = 0;          // sum of FrameInfo.sample_count
  uint64_t total_rows = 0;             // sum of FrameInfo.row_count
  uint64_t total_touches = 0;          // sum of FrameInfo.subcube_touch_count
  bool index_recovered = false;
  std::string recovery_note;
  std::vector<ChunkKindSummary> kinds;  // one entry per kind present, in ChunkKind order
};

// Reads the header, the index and every FRAME_INFO chunk (never the stream chunks).
// Throws volmem::Error (file, "chunk <k> (frame <f>)", problem) on a damaged trace.
TraceSummary summarize_trace(const TraceReader& reader);

// Human-readable text (several lines, ending in '\n').
std::string format_trace_summary_text(const TraceSummary& s, const pb::TraceHeader& header);
// One JSON object; has numeric top-level fields "frame_count" and "total_samples", "header" (the
// TraceHeader as protobuf JSON) and "chunks" (array of per-kind totals with bytes per sample).
std::string format_trace_summary_json(const TraceSummary& s, const pb::TraceHeader& header);

// What `tracegen info` calls: opens path, summarizes, formats as JSON or text. Throws volmem::Error.
std::string describe_trace(const std::string& path, bool json);

}  // namespace volmem
