// The RDRAM channel (MODEL.md §5, DESIGN §2.3): a saturating stream of random granule-sized fills
// achieves the configured sustained bandwidth, never more than the peak, for every shipped preset;
// too few internal banks limit it to K * bytes / (latency + transfer); an isolated fill is stored
// latency + transfer + SRAM store after its request.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "replay.h"
#include "models.h"
#include "rdram_channel.h"

namespace volmem::replay {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> shipped_presets() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory"))
    if (e.path().extension() == ".pbtxt") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Channel, EveryShippedPresetSustainsItsConfiguredBandwidth) {
  const auto presets = shipped_presets();
  ASSERT_GE(presets.size(), 9u);
  for (const std::string& p : presets) {
    const pb::MemoryConfig c = load_memory_config(p, {});
    const double got = measured_saturated_bandwidth_mbs(c);
    const double want = c.rdram().sustained_bandwidth_mbs();
    EXPECT_NEAR(got, want, 0.01 * want) << p;
    EXPECT_LE(got, c.rdram().peak_bandwidth_mbs() * (1 + 1e-6)) << p;
  }
}

TEST(Channel, TooFewInternalBanksLimitTheStreamToWhatTheyCanOverlap) {
  pb::MemoryConfig c = load_memory_config((fs::path(VOLMEM_SOURCE_DIR) / "configs/memory/paper.pbtxt").string(), {});
  // 32 B per fill at 480 MB/s is 66.7 ns on the bus; 120 ns to first data.
  const double bytes = 32, lat = 120, xfer = 32 / 480e-3;  // ns
  for (uint32_t k : {1u, 2u}) {
    c.mutable_rdram()->set_outstanding_requests(k);
    const double want = k * bytes / (lat + xfer) * 1e3;  // B/ns -> MB/s
    EXPECT_NEAR(measured_saturated_bandwidth_mbs(c), want, 0.01 * want) << "K = " << k;
  }
  c.mutable_rdram()->set_outstanding_requests(64);  // more banks than the bus can use: the bus limits
  EXPECT_NEAR(measured_saturated_bandwidth_mbs(c), 480.0, 4.8);
}

TEST(Channel, AnIsolatedFillIsStoredLatencyPlusTransferPlusStoreAfterItsRequest) {
  const pb::MemoryConfig c = load_memory_config((fs::path(VOLMEM_SOURCE_DIR) / "configs/memory/paper.pbtxt").string(), {});
  const ChannelTiming t = channel_timing(c);
  // 120 ns = 24 cycles to first data, 32 B in 13.33 cycles, 133 ns = 27 cycles to store: 65 cycles
  // (325 ns; the paper: "at least about 320 ns"), as before the channel ran in ticks.
  EXPECT_EQ(t.store_cycles, 27u);
  EXPECT_NEAR(double(t.xfer_ticks) / kTicksPerCycle, 32.0 * 200 / 480, 1e-3);
  EXPECT_EQ(ticks_to_cycles_ceil(Ticks(ns_to_ticks(120, 200)) + t.xfer_ticks) + t.store_cycles, 65u);
  // The SRAM write of a blocking cache: (n/2)^3 = 8 voxels per unit at 1 voxel per cycle.
  EXPECT_EQ(t.write_cycles, 8u);
}

}  // namespace
}  // namespace volmem::replay
