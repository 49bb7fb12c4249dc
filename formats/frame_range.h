// The one parser of `--frames` for every tool (replay run, tracegen export, analysis fidelity...).
// Forms: "A:B" (B exclusive), "A:" (A to the end), ":B" (0 to B), "A" (frame A alone).
#pragma once
#include <cstdint>
#include <string>

namespace volmem {

struct FrameRange {
  uint32_t first = 0;
  uint32_t end = UINT32_MAX;  // exclusive; UINT32_MAX means "to the last frame of the trace"
  bool open_end() const { return end == UINT32_MAX; }
};

// Throws Error(place "--frames") naming the text when it is not one of the forms above or
// selects no frame (B <= A).
FrameRange parse_frame_range(const std::string& text);

// A range checked against a trace of `frame_count` frames: an open end becomes frame_count; a
// range that starts or ends beyond the trace is refused (Error naming `trace_path`, "--frames"),
// never clipped silently. Resolving a resolved range gives it back; "0:" of a trace without frames
// resolves to the empty range 0:0.
FrameRange resolve_frame_range(const FrameRange& range, uint32_t frame_count, const std::string& trace_path);

}  // namespace volmem
