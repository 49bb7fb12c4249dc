// RDRAM channel with a fixed request latency (MODEL.md §5, C1, C2): every fill waits
// request_latency_ns + sram_write_ns before its data starts.
#include <cmath>

#include "models.h"

namespace volmem::replay {

uint64_t ns_to_cycles(double ns, double clock_mhz) {
  if (ns <= 0) return 0;
  return uint64_t(std::ceil(ns * clock_mhz / 1000.0 - 1e-9));
}

uint64_t fill_bytes_per_unit(const pb::MemoryConfig& c) {
  const uint64_t half = c.subcube_edge() / 2;
  const uint64_t bytes = half * half * half * 2;
  const uint64_t g = c.rdram().transfer_granule_bytes();
  return (bytes + g - 1) / g * g;
}

uint64_t fill_transfer_cycles(const pb::MemoryConfig& c) {
  const double x = double(fill_bytes_per_unit(c)) * c.clock_mhz() / c.rdram().sustained_bandwidth_mbs();
  return std::max<uint64_t>(1, uint64_t(std::ceil(x - 1e-9)));
}

namespace {
class FixedLatencyRdram final : public IRdram {
 public:
  explicit FixedLatencyRdram(const pb::MemoryConfig& c)
      : latency_(ns_to_cycles(c.rdram().request_latency_ns(), c.clock_mhz()) +
                 ns_to_cycles(c.rdram().sram_write_ns(), c.clock_mhz())) {}
  uint64_t latency_cycles(uint64_t) override { return latency_; }
  void reset() override {}

 private:
  uint64_t latency_;
};
}  // namespace

std::unique_ptr<IRdram> make_rdram_fixed(const pb::MemoryConfig& c) { return std::make_unique<FixedLatencyRdram>(c); }

}  // namespace volmem::replay
