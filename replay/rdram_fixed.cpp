// RDRAM channel with a fixed request latency (MODEL.md §5, C2): every fill's data starts
// request_latency_ns after its issue (or after the previous fill's data, whichever is later). The
// channel-wide timing (bus ticks, SRAM store, saturated throughput) is defined here too.
#include <cmath>
#include <limits>

#include "mapper_sparse.h"
#include "memory_system.h"
#include "models.h"
#include "rdram_channel.h"

namespace volmem::replay {

uint64_t ns_to_cycles(double ns, double clock_mhz) {
  if (ns <= 0) return 0;
  return uint64_t(std::ceil(ns * clock_mhz / 1000.0 - 1e-9));
}

uint64_t ns_to_ticks(double ns, double clock_mhz) {
  if (ns <= 0) return 0;
  return uint64_t(std::ceil(ns * clock_mhz / 1000.0 * double(kTicksPerCycle) - 1e-6));
}

uint64_t fill_bytes_per_unit(const pb::MemoryConfig& c) {
  const uint64_t half = c.subcube_edge() / 2;
  const uint64_t bytes = half * half * half * 2;
  const uint64_t g = c.rdram().transfer_granule_bytes();
  return (bytes + g - 1) / g * g;
}

ChannelTiming channel_timing(const pb::MemoryConfig& c) {
  ChannelTiming t;
  const double cycles = double(fill_bytes_per_unit(c)) * c.clock_mhz() / c.rdram().sustained_bandwidth_mbs();
  t.xfer_ticks = std::max<uint64_t>(1, uint64_t(std::llround(cycles * double(kTicksPerCycle))));  // nearest: no drift either way
  t.store_cycles = ns_to_cycles(c.rdram().sram_write_ns(), c.clock_mhz());
  const double half = c.subcube_edge() / 2;
  const double rate = c.cache().sram_write_voxels_per_cycle();
  t.write_cycles = std::max<uint64_t>(1, uint64_t(std::ceil(half * half * half / rate - 1e-9)));
  t.outstanding = std::max<uint32_t>(1, c.rdram().outstanding_requests());
  return t;
}

double measured_saturated_bandwidth_mbs(const pb::MemoryConfig& c, uint32_t fills) {
  fills = std::max<uint32_t>(fills, 2);
  std::unique_ptr<IRdram> rdram = make_rdram(c);
  MemoryParams p;
  p.banks = 2;
  p.slots = fills;
  p.prefetch = false;  // demand fills: eligible when assigned, no bank rotation in the way
  p.channel = channel_timing(c);
  // Sub-cube ids one row plus one fill apart: no fill starts in the row the previous one ended in.
  const uint64_t stride = c.rdram().row_bytes() / std::max<uint64_t>(1, fill_bytes_per_unit(c)) + 2;
  MemorySystem<SparseMapper> mem(p, uint64_t(fills) * stride, rdram.get());
  for (uint32_t i = 0; i < fills; ++i) mem.demand(uint64_t(i) * stride, 0, 0);
  const double bytes = double(fill_bytes_per_unit(c)) * (fills - 1);
  const double first_ticks = double(mem.first_data_start_ticks());
  const double cycles = (double(mem.last_bus_done_ticks()) - first_ticks) / double(kTicksPerCycle) -
                        double(p.channel.xfer_ticks) / double(kTicksPerCycle);  // fills-1 transfers after the first
  if (cycles <= 0) return std::numeric_limits<double>::infinity();
  return bytes / cycles * c.clock_mhz();  // bytes per cycle * Mcycles/s = MB/s
}

namespace {
class FixedLatencyRdram final : public IRdram {
 public:
  explicit FixedLatencyRdram(const pb::MemoryConfig& c) : latency_(ns_to_ticks(c.rdram().request_latency_ns(), c.clock_mhz())) {}
  uint64_t latency_ticks(uint64_t) override { return latency_; }
  void reset() override {}

 private:
  uint64_t latency_;
};
}  // namespace

std::unique_ptr<IRdram> make_rdram_fixed(const pb::MemoryConfig& c) { return std::make_unique<FixedLatencyRdram>(c); }

}  // namespace volmem::replay
