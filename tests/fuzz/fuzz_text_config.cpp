// Fuzzes the text-format config parser (memory configs, camera paths, transfer functions) and the
// --set override parser: the input's first line is an override, the rest a MemoryConfig.
#include <string>

#include "memory.pb.h"
#include "status.h"
#include "text_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const size_t nl = text.find('\n');
  volmem::pb::MemoryConfig c;
  try {
    volmem::parse_text_config(nl == std::string::npos ? text : text.substr(nl + 1), "fuzz", &c);
    if (nl != std::string::npos) volmem::apply_override(text.substr(0, nl), &c);
    (void)volmem::to_text(c);
  } catch (const volmem::Error&) {
  }
  return 0;
}
