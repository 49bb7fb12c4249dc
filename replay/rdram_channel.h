// The RDRAM channel's fill timing (MODEL.md §5), in one place for the voxel-level and sub-cube-level
// engines (memory_system.h), the analytic level and the report's saturated-throughput figure.
//
// A channel has K = `outstanding_requests` internal banks. A fill occupies one of them from its issue
// until its last byte has left the channel (the bank's row is open and its columns stream out); the
// data bus is shared and moves one fill's bytes in bytes / sustained_bandwidth. So a saturating stream
// of random fills runs at min(sustained, K * bytes / (latency + bytes / sustained)): the configured
// sustained figure once K covers the latency (DESIGN §2.3, "the internal banks hide the latency").
// Storing the data into the cache SRAM (`sram_write_ns`) happens on the cache side after the last
// byte: it delays when the fill is usable, never the channel.
//
// The bus runs in ticks of 1/kTicksPerCycle pipeline cycle, so a transfer of 13.33 cycles (32 B at
// 480 MB/s, 200 MHz) is not rounded to 14 (which would cap the channel at 457 MB/s). Issue times and
// everything the renderer sees (done = stored) are whole cycles.
#pragma once
#include <cstdint>

#include "memory.pb.h"

namespace volmem::replay {

inline constexpr uint64_t kTicksPerCycle = 4096;
using Ticks = unsigned __int128;  // cycles * 4096 stays exact however long a frame runs

struct ChannelTiming {
  uint64_t xfer_ticks = kTicksPerCycle;  // data-bus time of one fill per unit at the sustained bandwidth
  uint64_t store_cycles = 0;             // sram_write_ns: last byte -> stored in the SRAM (cache side)
  uint64_t write_cycles = 1;             // blocking cache: SRAM write cycles of one fill's voxels per unit
  uint32_t outstanding = 1;              // K: internal banks, requests in flight
};

ChannelTiming channel_timing(const pb::MemoryConfig& c);

inline uint64_t ticks_to_cycles_ceil(Ticks t) { return uint64_t((t + kTicksPerCycle - 1) / kTicksPerCycle); }

// What a saturating stream of random fills achieves on this channel, in MB/s per channel, measured by
// timing `fills` fills (all eligible at time 0, sub-cube ids spread over the address space so a row
// model sees random rows) through the same code the engines use. From the first fill's first byte to
// the last fill's last byte. The stream is periodic after its first fills, so 512 give the figure
// 4096 do on every shipped preset, at an eighth of the cost (every replay, analytic ones too, pays it).
double measured_saturated_bandwidth_mbs(const pb::MemoryConfig& c, uint32_t fills = 512);

}  // namespace volmem::replay
