// The reference simulator against hand-derived MODEL.md timings on tiny frames, plus its invariants
// on synthetic scenes. These pin the reference itself before it is used to judge the fast engine.
#include <gtest/gtest.h>

#include "reference_sim.h"
#include "synthetic_scene.h"
#include "trace_builder.h"

namespace volmem {
namespace {

using reference::FrameResult;
using reference::SimSetup;
using reference::simulate_frame;

// The paper's RDRAM (MODEL C1/C2, §5): request to first data 24 cycles, the bus moves 32 B in
// 13.33 cycles (ticks, not rounded to cycles), stored 27 cycles (133 ns) after the last byte, two
// internal banks: an isolated fill is stored ceil(24 + 13.33) + 27 = 65 cycles after its request.
pb::MemoryConfig paper_like() {
  pb::MemoryConfig c;
  c.set_clock_mhz(200);
  c.set_subcube_edge(4);
  c.mutable_rdram()->set_request_latency_ns(120);
  c.mutable_rdram()->set_sustained_bandwidth_mbs(480);
  c.mutable_rdram()->set_transfer_granule_bytes(32);
  c.mutable_rdram()->set_outstanding_requests(2);
  c.mutable_rdram()->set_sram_write_ns(133);
  c.mutable_cache()->set_banks(3);
  c.mutable_prefetch()->set_mode(pb::PrefetchConfig::ORACLE);
  c.mutable_prefetch()->set_lookahead_slices(2);
  c.mutable_post_cache()->set_entries(0);
  c.set_pipelines(1);
  c.set_read_ports_per_unit(1);
  return c;
}

// One scanline along x: bases x = 0..13 at y = z = 0 in a 16^3 volume, one slice.
FrameTrace one_row() {
  const uint32_t dims[3] = {16, 16, 16};
  FrameBuilder b(0, dims, 4);
  for (int i = 0; i < 14; ++i) b.add_sample(0, 0, i, int64_t(i) * kFixedOne + kFixedOne / 4, kFixedOne / 4, kFixedOne / 4);
  return b.finish();
}

SimSetup setup16(uint64_t bank_voxels) {
  SimSetup s;
  s.dims[0] = s.dims[1] = s.dims[2] = 16;
  s.bank_size_voxels = bank_voxels;
  return s;
}

TEST(ReferenceSim, DemandFetchWithoutPrefetchCostsLatencyPlusTransferPerMiss) {
  pb::MemoryConfig c = paper_like();
  c.mutable_prefetch()->set_mode(pb::PrefetchConfig::NONE);
  FrameResult r = simulate_frame(one_row(), c, setup16(16 * 64));
  // Units of even x parity need x sub-cubes 0,1,2,3 first at bases 0,3,7,11: four misses of 51+14.
  EXPECT_EQ(r.samples, 14u);
  EXPECT_EQ(r.subcube_fills, 4u);
  EXPECT_EQ(r.stalls[reference::kDemandMiss], 4u * 65);
  EXPECT_EQ(r.cycles, 14u + 4 * 65);
  EXPECT_EQ(r.main_cache_reads, 8u * 14);
  EXPECT_EQ(r.post_cache_hits, 0u);
  EXPECT_EQ(r.hazards, 0u);
  EXPECT_EQ(r.rdram_bytes, 4u * 32 * 8);
  EXPECT_EQ(r.max_unit_reads, 14u);
}

TEST(ReferenceSim, OnePostCacheEntryHalvesReadsAlongX) {
  pb::MemoryConfig c = paper_like();
  c.mutable_prefetch()->set_mode(pb::PrefetchConfig::NONE);
  c.mutable_post_cache()->set_entries(1);
  FrameResult r = simulate_frame(one_row(), c, setup16(16 * 64));
  // After the first sample, each step of the base along x changes the voxel of one x-parity class.
  EXPECT_EQ(r.main_cache_reads, 8u + 13 * 4);
  EXPECT_EQ(r.post_cache_hits, 13u * 4);
  EXPECT_EQ(r.cycles, 14u + 4 * 65);
}

TEST(ReferenceSim, StartupRotationWaitSplitsIntoBankWaitAndBandwidth) {
  FrameResult r = simulate_frame(one_row(), paper_like(), setup16(16 * 64));
  // Four fills at time 0, K = 2 (x = 13.333 cycles): the bus is done at 24 + x, 24 + 2x, then (the
  // third waits for the first's bank) 48 + 2x and 48 + 3x = 88, so stored at 65, 78, 102, 115. The
  // last fill's ideal completion is ceil(0 + 24 + x) + 27 = 65: [0,65) bank_wait, [65,115) bandwidth.
  EXPECT_EQ(r.stalls[reference::kBankWait], 65u);
  EXPECT_EQ(r.stalls[reference::kBandwidth], 50u);
  EXPECT_EQ(r.cycles, 115u + 14);
  EXPECT_EQ(r.bank_rotations, 1u);
  EXPECT_EQ(r.subcube_fills, 4u);
}

TEST(ReferenceSim, TwoPipelinesAlternateOnOnePort) {
  pb::MemoryConfig c = paper_like();
  c.set_pipelines(2);
  FrameResult r = simulate_frame(one_row(), c, setup16(16 * 64));
  // Both need all 8 units in every cycle; priority alternates, so 14 samples take 14 cycles after
  // the 115-cycle wait; pipeline 1 finishes last with 7 port stalls.
  EXPECT_EQ(r.cycles, 115u + 14);
  EXPECT_EQ(r.ideal_cycles, 7u);
  EXPECT_EQ(r.stalls[reference::kPortContention], 7u);
  EXPECT_EQ(r.stalls[reference::kBankWait] + r.stalls[reference::kBandwidth], 115u);
  // Two ports: no contention at all.
  c.set_read_ports_per_unit(2);
  FrameResult r2 = simulate_frame(one_row(), c, setup16(16 * 64));
  EXPECT_EQ(r2.stalls[reference::kPortContention], 0u);
  EXPECT_EQ(r2.cycles, 115u + 7);
}

TEST(ReferenceSim, BlockingCacheFreezesDuringEveryWrite) {
  pb::MemoryConfig c = paper_like();
  c.mutable_cache()->set_blocking(true);
  FrameResult r = simulate_frame(one_row(), c, setup16(16 * 64));
  // All four fills finish during the startup wait, so nothing is left to block.
  EXPECT_EQ(r.stalls[reference::kWriteBlock], 0u);
  // Without prefetch the demand fills' writes happen inside their own freeze: still demand_miss.
  c.mutable_prefetch()->set_mode(pb::PrefetchConfig::NONE);
  FrameResult r2 = simulate_frame(one_row(), c, setup16(16 * 64));
  EXPECT_EQ(r2.stalls[reference::kWriteBlock], 0u);
  EXPECT_EQ(r2.stalls[reference::kDemandMiss], 4u * 65);
}

struct SceneCase {
  testscene::PathKind kind;
  bool perspective;
};

class ReferenceScenes : public ::testing::TestWithParam<SceneCase> {};

TEST_P(ReferenceScenes, InvariantsHoldAndUndersizedBanksGiveHazards) {
  const uint32_t dims[3] = {32, 32, 32};
  auto cams = testscene::make_path(GetParam().kind, GetParam().perspective, 32, 2, 24);
  SimSetup s;
  s.dims[0] = s.dims[1] = s.dims[2] = 32;
  for (const auto& cam : cams) {
    FrameTrace frame = testscene::synthetic_frame(0, dims, 4, cam);
    ASSERT_GT(frame.sample_count(), 0u);
    for (uint32_t p : {1u, 2u, 3u}) {
      pb::MemoryConfig c = paper_like();
      c.set_pipelines(p);
      c.mutable_post_cache()->set_entries(1);
      s.bank_size_voxels = 32 * 32 * 16;  // the N^2 * 4n bound
      FrameResult r = simulate_frame(frame, c, s);
      EXPECT_EQ(r.samples, frame.sample_count());
      EXPECT_GE(r.cycles, r.ideal_cycles);
      EXPECT_GE(r.cycles, r.max_unit_reads);
      EXPECT_GE(r.subcube_fills, r.subcubes_touched);
      EXPECT_EQ(r.hazards, 0u) << "P=" << p;
      EXPECT_EQ(r.main_cache_reads + r.post_cache_hits, 8 * r.samples);
      EXPECT_GE(r.bank_rotations, 1u);
      s.bank_size_voxels = 64 * 4;  // four sub-cubes per bank: far too small
      FrameResult bad = simulate_frame(frame, c, s);
      EXPECT_GT(bad.hazards, 0u) << "P=" << p;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Paths, ReferenceScenes,
                         ::testing::Values(SceneCase{testscene::PathKind::kOrbit, true},
                                           SceneCase{testscene::PathKind::kOrbit, false},
                                           SceneCase{testscene::PathKind::kFlyThrough, true},
                                           SceneCase{testscene::PathKind::kWalkThrough, true}));

}  // namespace
}  // namespace volmem
