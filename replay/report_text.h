// Readable text form of a replay report (stdout of `replay run`).
#pragma once
#include <string>

#include "report.pb.h"

namespace volmem::replay {

std::string report_table(const pb::ReplayReport& r);
// Sets every unset field of msg (recursively) to its default so text/JSON output shows the effective
// configuration in full.
void fill_defaults(google::protobuf::Message* msg);

}  // namespace volmem::replay
