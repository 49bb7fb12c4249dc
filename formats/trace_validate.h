// Private to the formats library. FORMAT.md §10: the frame validation that the reader runs on every
// decoded frame and the writer on every frame before it writes it, so the writer never writes a file
// the reader refuses.
#pragma once

#include "trace_codec.h"
#include "trace_io.h"

namespace volmem::trace_detail {

// Everything FORMAT.md §Validation lists; throws StreamProblem. info is passed apart so the writer can
// check a completed copy; check_begins: sample_begin is derived by the reader, frames handed to the
// writer need not fill it. check_subcube_hash / check_voxel_hash: recompute the stream's hash and compare
// it with info's (the writer skips a hash it has just computed from the same frame itself).
void validate_frame_against(const FrameTrace& t, const pb::FrameInfo& info, const pb::TraceHeader& header,
                            bool check_begins, bool check_subcube_hash = true, bool check_voxel_hash = true);

// Whether the header's `levels` list the stream ("subcube", "voxel"), which every frame must then carry.
bool header_lists(const pb::TraceHeader& h, const char* level);

}  // namespace volmem::trace_detail
