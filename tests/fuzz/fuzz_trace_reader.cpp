// Fuzzes the trace container reader (FORMAT.md): open (magic, versions, header, index or the recovery
// scan), then every frame's info, Need lists (format 1.2), streams (with validation against the header)
// and reference image.
#include "fuzz_input.h"
#include "status.h"
#include "trace_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  volmem::fuzz::MemFile f(data, size);
  try {
    volmem::TraceReader r(f.path());
    for (uint32_t k = 0; k < r.frame_count() && k < 64; ++k) {
      try {
        volmem::FrameTrace lists;
        (void)r.read_frame_need_lists(k, lists);
      } catch (const volmem::Error&) {
      }
      try {
        (void)r.read_frame(k, {});
        if (r.has_image(k)) (void)r.read_image(k);
      } catch (const volmem::Error&) {
      }
    }
  } catch (const volmem::Error&) {
  }
  return 0;
}
