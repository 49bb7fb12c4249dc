// Helpers for the analysis tests: hand-made reports (temporary directories: tests/common/temp_dir.h).
#pragma once
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "report.pb.h"
#include "temp_dir.h"

namespace volmem::analysis::testing {

using volmem::testing::TempDir;
using volmem::testing::write_text;

// A plausible report: 2 frames of 1e6 samples at 200 MHz, some stalls, an image comparison.
inline pb::ReplayReport sample_report() {
  pb::ReplayReport r;
  r.set_trace("scene.trace");
  r.set_fidelity("data");
  r.mutable_config()->set_clock_mhz(200);
  pb::FrameStats* t = r.mutable_totals();
  t->set_samples(2000000);
  t->set_ideal_cycles(1000000);
  t->set_cycles(1100000);
  t->set_frame_seconds(1100000 / 200e6);
  t->set_fps(2 / (1100000 / 200e6));
  t->mutable_stall_cycles()->set_bank_wait(60000);
  t->mutable_stall_cycles()->set_bandwidth(40000);
  t->set_main_cache_reads(9000000);
  t->set_post_cache_hits(7000000);
  t->set_rdram_bytes(64000000);
  t->set_subcube_fills(500000);
  t->set_subcubes_touched(400000);
  r.mutable_image()->set_identical(true);  // psnr_db absent: infinite
  r.mutable_image()->set_pixels(131072);
  r.mutable_sram()->set_cache_bits(201326592);
  r.mutable_sram()->set_mapper_bits(39845888);
  r.mutable_sram()->set_total_bits(241172480);
  r.add_frames()->set_frame(0);
  r.add_frames()->set_frame(1);
  return r;
}

}  // namespace volmem::analysis::testing
