// The per-work-unit Need lists (since format 1.2; trace.proto NeedLists, FORMAT.md §5 "Need lists"):
// per slice of a frame, its distinct sub-cubes in first-touch order with the unit ordinal of the first
// touch, the rows the touches span and the ordinal of the first touch in the last of them. replay's
// sub-cube level (replay/MODEL.md §8) builds its per-unit events from them instead of decoding the
// sub-cube stream. tracegen computes them at record time (tracegen/recorder.cpp); the writer stores
// them in the SUBCUBE chunk behind the stream, in a zstd skippable frame, so older readers skip them.
//
// compute_need_lists is one pass over the decoded sub-cube stream with two arrays indexed by the
// sub-cube id (stamped per unit, never cleared), no hash lookup per touch.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "chunk_format.h"
#include "trace_model.h"

namespace volmem {

// What compute_need_lists keeps from frame to frame: its per-sub-cube array (for a 512^3 volume 2 M
// sub-cubes, 25 MB), so that a recording allocates and clears it once, not per frame.
class NeedListsScratch {
 public:
  NeedListsScratch();
  ~NeedListsScratch();
  NeedListsScratch(const NeedListsScratch&) = delete;
  NeedListsScratch& operator=(const NeedListsScratch&) = delete;
  class Stamps;

 private:
  friend void compute_need_lists(FrameTrace& t, NeedListsScratch* scratch, pb::FrameSummary* summary);
  friend void compute_encoded_need_lists(const FrameTrace& t, NeedListsScratch* scratch, pb::FrameSummary* summary,
                                         std::string& out);
  std::unique_ptr<Stamps> stamps_;
  // compute_encoded_need_lists's: one unit's entries and the message's six columns
  FrameVector<NeedEntry> unit_entries_;
  std::string columns_[6];
};

// Fills t.need_units / t.need and sets t.has_need from t's sub-cube stream (requires t.has_subcubes).
// Work units are the slices with samples, in render order (segment_rows 0), as the FRAME_INFO summary's.
// The vectors keep their capacity (a recycled frame's); with a summary cut for slices in t.info they
// are reserved to its exact unit and entry counts. scratch: kept by callers that compute many frames.
// summary: when given, also set to the FRAME_INFO summary cut for slices, the one compute_frame_summary(t,
// 0) gives (frame_summary.h), from the same pass: a unit's Need entries are the touches that summary counts.
void compute_need_lists(FrameTrace& t, NeedListsScratch* scratch = nullptr, pb::FrameSummary* summary = nullptr);

// The same pass, for a writer that stores the lists without using them: out is set to the NeedLists
// message trace_detail::encode_need_lists writes after compute_need_lists (the same bytes), built
// unit by unit, so the frame's entries are never held at once; t is not changed (its need vectors are
// left as they are). summary as compute_need_lists's.
void compute_encoded_need_lists(const FrameTrace& t, NeedListsScratch* scratch, pb::FrameSummary* summary,
                                std::string& out);

// The Need lists' unit and entry counts against FRAME_INFO, before anything is sized from them: with a
// summary cut for slices, units = its units and entries = the sum of its unit_need; without one, units
// <= row_count and entries <= subcube_touch_count (when recorded). Throws as validate_need_lists.
void check_need_counts(uint64_t units, uint64_t entries, const pb::FrameInfo& info, const std::string& file);

// Checks t's Need lists against the frame: check_need_counts, unit slices strictly increasing and
// (when FrameInfo has a summary cut for slices) equal to the summary's units, entries per unit =
// unit_need, ids below
// `subcube_count`, ids distinct within a unit, `first` within the unit's samples and nondecreasing,
// `first + last` within the unit's samples, `row_span` below the unit's rows, `last` = 0 iff
// `row_span` = 0 and `last` >= `row_span`. Throws volmem::Error(file, "frame F: need.<field>", problem).
void validate_need_lists(const FrameTrace& t, const pb::FrameInfo& info, uint64_t subcube_count,
                         const std::string& file);

// gx*gy*gz of the header's volume for sub-cube edge `edge` (0 when the header or edge give none).
uint64_t subcube_grid_count(const pb::TraceHeader& header, uint32_t edge);

namespace trace_detail {
// The NeedLists message of t (protobuf wire format, packed columns in field-number order) into out.
void encode_need_lists(const FrameTrace& t, std::string& out);
// Decodes a NeedLists message into t.need_units / t.need (sets has_need) and its frame number, all 64
// bits of it, into *frame. Returns nullptr or the problem (malformed wire bytes, column lengths that
// disagree, values out of range); column lengths that disagree with `info` throw (check_need_counts,
// naming `file`) before anything is allocated. The entries still need validate_need_lists.
const char* decode_need_lists(Bytes bytes, const pb::FrameInfo& info, const std::string& file, FrameTrace& t,
                              uint64_t* frame);

// The zstd skippable frame (RFC 8878 §3.1.2) that carries the Need lists behind the stream's zstd frame
// in a SUBCUBE chunk's payload: 4-byte magic, 4-byte content length, then one zstd frame of the
// NeedLists message. Magic 0x184D2A5E (the skippable range is 0x184D2A50..5F).
inline constexpr uint32_t kNeedSkippableMagic = 0x184D2A5E;
}  // namespace trace_detail

}  // namespace volmem
