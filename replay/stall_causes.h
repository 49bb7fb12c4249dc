// The stall causes of MODEL.md §3 (report.proto StallCycles), in the order every table, CSV, JSON and
// plot lists them: one row per cause, so a new cause is one proto field plus one row here.
#pragma once
#include <array>
#include <cstdint>

#include "report.pb.h"

namespace volmem::replay {

struct StallCause {
  const char* name;    // the StallCycles field: JSON key, CSV column, `analysis compare` metric and
                       // `replay run` table column stall.<name>
  const char* title;   // plot legends
  uint64_t (pb::StallCycles::*get)() const;
  void (pb::StallCycles::*set)(uint64_t);

  uint64_t of(const pb::StallCycles& s) const { return (s.*get)(); }
};

inline constexpr std::array<StallCause, 5> kStallCauses = {{
    {"demand_miss", "demand miss", &pb::StallCycles::demand_miss, &pb::StallCycles::set_demand_miss},
    {"bank_wait", "bank wait", &pb::StallCycles::bank_wait, &pb::StallCycles::set_bank_wait},
    {"write_block", "write block", &pb::StallCycles::write_block, &pb::StallCycles::set_write_block},
    {"bandwidth", "RDRAM bandwidth", &pb::StallCycles::bandwidth, &pb::StallCycles::set_bandwidth},
    {"port_contention", "port contention", &pb::StallCycles::port_contention,
     &pb::StallCycles::set_port_contention},
}};
// The rows follow the proto's field numbers 1..5 (tests/replay check names and count against the descriptor).
static_assert(pb::StallCycles::kDemandMissFieldNumber == 1 && pb::StallCycles::kBankWaitFieldNumber == 2 &&
              pb::StallCycles::kWriteBlockFieldNumber == 3 && pb::StallCycles::kBandwidthFieldNumber == 4 &&
              pb::StallCycles::kPortContentionFieldNumber == 5);

inline uint64_t total_stalls(const pb::StallCycles& s) {
  uint64_t t = 0;
  for (const StallCause& c : kStallCauses) t += c.of(s);
  return t;
}

// into += s, cause by cause.
inline void add_stalls(pb::StallCycles* into, const pb::StallCycles& s) {
  for (const StallCause& c : kStallCauses) (into->*c.set)(c.of(*into) + c.of(s));
}

}  // namespace volmem::replay
