#include "replay_inputs.h"

#include <cstdio>
#include <fstream>
#include <new>
#include <vector>

#include <google/protobuf/util/message_differencer.h>
#include <xxhash.h>

#include "replay.h"
#include "report_text.h"
#include "status.h"

namespace volmem::analysis {

std::string trace_fingerprint(const std::string& trace_path) {
  std::ifstream in(trace_path, std::ios::binary);
  if (!in) throw Error(trace_path, "", "cannot open");
  XXH3_state_t* state = XXH3_createState();
  if (!state) throw std::bad_alloc();
  XXH3_64bits_reset(state);
  std::vector<char> buf(1 << 20);
  uint64_t bytes = 0;
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    XXH3_64bits_update(state, buf.data(), size_t(in.gcount()));
    bytes += uint64_t(in.gcount());
  }
  const bool failed = in.bad();
  const uint64_t h = XXH3_64bits_digest(state);
  XXH3_freeState(state);
  if (failed) throw Error(trace_path, "", "read failed");
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return std::to_string(bytes) + " bytes, xxh3 " + hex;
}

std::string replay_inputs_differ(const pb::ReplayReport& report, const ReplayInputs& inputs) {
  if (report.fidelity() != inputs.fidelity) return "fidelity " + report.fidelity() + ", now " + inputs.fidelity;
  if (report.tool_version() != VOLMEM_VERSION)
    return "replayed by volmem " + report.tool_version() + ", now " + std::string(VOLMEM_VERSION);
  pb::MemoryConfig expected = replay::load_memory_config(inputs.config, inputs.overrides);
  pb::MemoryConfig recorded = report.config();
  replay::fill_defaults(&expected);
  replay::fill_defaults(&recorded);
  if (!google::protobuf::util::MessageDifferencer::Equals(expected, recorded))
    return "another memory config (" + (recorded.name().empty() ? std::string("unnamed") : recorded.name()) +
           ", now " + inputs.config + (inputs.overrides.empty() ? "" : " with its overrides") + ")";
  return "";
}

void refuse_stale_results(const std::string& dir, const std::string& what, const std::vector<std::string>& stale,
                          const std::string& force_does) {
  throw Error(dir, "", std::to_string(stale.size()) + " " + what + " made with other inputs (" + stale.front() +
                           (stale.size() > 1 ? "; and " + std::to_string(stale.size() - 1) + " more" : "") +
                           "): pass --force to " + force_does + ", or choose another --out");
}

}  // namespace volmem::analysis
