// Fuzzes the JSON report reader (read_json_file into a ReplayReport, as analysis compare/collect use it).
#include "fuzz_input.h"
#include "json_io.h"
#include "report.pb.h"
#include "status.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  volmem::fuzz::MemFile f(data, size);
  volmem::pb::ReplayReport r;
  try {
    volmem::read_json_file(f.path(), &r);
    (void)volmem::to_json(r);
  } catch (const volmem::Error&) {
  }
  return 0;
}
