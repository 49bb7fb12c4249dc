// Private to the formats library. FORMAT.md §5 SUBCUBE and VOXEL: the columnar stream codecs between
// a FrameTrace and the chunk payloads, used by the writer (encode) and the reader (decode). Their
// problems, and those of the validation that runs beside them, are StreamProblems: the caller knows
// the chunk and turns one into a volmem::Error there.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "chunk_format.h"
#include "trace_io.h"
#include "trace_model.h"

namespace volmem::trace_detail {

// Problem found while decoding or validating; the caller turns it into a volmem::Error at its chunk.
struct StreamProblem {
  ChunkKind where;
  std::string what;
};
[[noreturn]] inline void problem(ChunkKind where, std::string what) { throw StreamProblem{where, std::move(what)}; }

template <class T>
std::string num(T v) { return std::to_string(v); }

// Serialises the stream into out (cleared first). Rows must be in render order and touches/runs
// sorted within each row (validate_frame_against checks both before the writer encodes).
void encode_subcubes(const FrameTrace& t, std::string& out);
// The same bytes without holding them: begin(length) first (the message's exact length, from a sizing
// pass over the same values), then the message to sink(bytes, n) in order, 64 KiB at a time. Returns
// the length.
uint64_t encode_subcubes_streamed(const FrameTrace& t, const std::function<void(uint64_t)>& begin,
                                  const std::function<void(const char*, size_t)>& sink);
void encode_voxels(const FrameTrace& t, std::string& out);

// Decodes the stream's frame number into *frame and the rows/touches into t.
void decode_subcubes(Bytes bytes, FrameTrace& t, uint32_t* frame);
// Decodes into t. If t already holds rows (from the sub-cube stream), row order and sample counts
// must agree with them.
void decode_voxels(Bytes bytes, FrameTrace& t, bool rows_known, uint32_t* frame);

// Row ordinals of first samples (sample_begin) and touch/run contiguity are derived, not stored.
void assign_sample_begins(FrameTrace& t);

}  // namespace volmem::trace_detail
