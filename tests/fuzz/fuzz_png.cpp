// Fuzzes the image readers: PNG (libpng's simplified API, size limits) and the exact float format.
#include "fuzz_input.h"
#include "image.h"
#include "status.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  volmem::fuzz::MemFile f(data, size);
  try {
    (void)volmem::read_png(f.path());
  } catch (const volmem::Error&) {
  }
  try {
    (void)volmem::read_exact_image(f.path());
  } catch (const volmem::Error&) {
  }
  return 0;
}
