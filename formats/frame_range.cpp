#include "frame_range.h"

#include <charconv>

#include "status.h"

namespace volmem {

FrameRange parse_frame_range(const std::string& text) {
  auto number = [&](const std::string& part, uint32_t fallback) -> uint32_t {
    if (part.empty()) return fallback;
    uint32_t v = 0;
    auto [p, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (ec != std::errc() || p != part.data() + part.size())
      throw Error("", "--frames", "'" + text + "' is not A:B, A:, :B or A (frame numbers)");
    return v;
  };
  if (text.empty()) throw Error("", "--frames", "empty frame range (expected A:B, A:, :B or A)");
  FrameRange r;
  const size_t colon = text.find(':');
  if (colon == std::string::npos) {
    r.first = number(text, 0);
    if (r.first == UINT32_MAX) throw Error("", "--frames", "'" + text + "' is beyond any trace");
    r.end = r.first + 1;
    return r;
  }
  r.first = number(text.substr(0, colon), 0);
  r.end = number(text.substr(colon + 1), UINT32_MAX);
  if (r.end <= r.first) throw Error("", "--frames", "'" + text + "' selects no frame (B must exceed A)");
  return r;
}

FrameRange resolve_frame_range(const FrameRange& range, uint32_t frame_count, const std::string& trace_path) {
  FrameRange r = range;
  if (r.open_end()) r.end = frame_count;
  // A trace without frames still has a whole (empty) selection: replaying it reports no frames.
  const bool selects_none = r.first == r.end && frame_count > 0;
  if (r.end > frame_count || r.first > r.end || selects_none)
    throw Error(trace_path, "--frames",
                std::to_string(range.first) + ":" + (range.open_end() ? "" : std::to_string(range.end)) +
                    " is beyond the trace's " + std::to_string(frame_count) + " frames (0:" +
                    std::to_string(frame_count) + ")");
  return r;
}

}  // namespace volmem
