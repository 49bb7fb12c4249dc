// The opt-in part of the size extremes (label large, tests/extremes/README.md): a 4096x4096 image, the
// whole 2048^3 volume in one view, and the 2048^3 walk-through replayed.
#include <chrono>

#include "extremes_util.h"
#include "replay.h"

namespace extremes {
namespace {

// Opt-in (label large): the same walk-through replayed (sparse mapper over the 1.3e8-entry sub-cube
// grid), oracle and geometric prefetch. Both prefetchers now scale with what the camera touches, not
// with the whole sub-cube grid (findings F1/F2 of docs/extremes.md, fixed).
TEST(Volume2048Large, ReplayWalkThrough) {
  Scene scene(request("marschner-lobb:size=2048", 16, 16));
  const vt::RenderedFrame rf = scene.render(corner_walk_camera(), 2);
  const FrameCheck fc = check_frame(scene, rf);
  TempDir dir;
  std::vector<vt::RenderedFrame> frames{rf};
  write_trace(dir.file("big.trace"), scene.header, frames);
  volmem::TraceReader reader(dir.file("big.trace"));
  for (auto mode : {pb::PrefetchConfig::ORACLE, pb::PrefetchConfig::GEOMETRIC}) {
    const auto t0 = std::chrono::steady_clock::now();
    pb::MemoryConfig cfg = volmem::replay::load_memory_config(memory_config("paper"), {});
    cfg.mutable_prefetch()->set_mode(mode);
    volmem::replay::ReplayOptions opt;
    opt.threads = 1;
    const pb::ReplayReport rep = volmem::replay::run_replay(reader, cfg, opt);
    const pb::FrameStats& s = rep.frames(0);
    EXPECT_EQ(s.samples(), fc.samples);
    EXPECT_EQ(s.subcubes_touched(), fc.distinct_subcubes);
    EXPECT_GE(s.subcube_fills(), s.subcubes_touched());
    EXPECT_EQ(s.hazards(), 0u);
    EXPECT_EQ(s.stall_cycles().demand_miss(), 0u);
    EXPECT_GE(s.cycles(), s.ideal_cycles());
    EXPECT_EQ(rep.sram().mapper_entries(), uint64_t(512) * 512 * 512);
    std::printf("2048^3 replay (%s): %.2f s\n", pb::PrefetchConfig::Mode_Name(mode).c_str(), seconds_since(t0));
  }
}

// Opt-in (label large): a 4096x4096 image of a tiny volume: the 2 x 256 MB accumulation buffers and
// 16.7 M rays per slice.
TEST(ImageSizeLarge, Image4096x4096) {
  const auto t0 = std::chrono::steady_clock::now();
  Scene scene(request("marschner-lobb:size=4", 4096, 4096));
  const vt::RenderedFrame rf = scene.render(camera(0.2, 0.1, 3), 2);
  EXPECT_EQ(rf.image.width, 4096u);
  EXPECT_EQ(rf.image.height, 4096u);
  EXPECT_TRUE(image_finite(rf.image));
  uint64_t samples = 0;
  for (const auto& r : rf.trace.rows) samples += r.sample_count;
  EXPECT_EQ(samples, rf.trace.info.sample_count());
  EXPECT_GT(samples, 0u);
  std::printf("4096x4096: %llu samples in %.2f s\n", (unsigned long long)samples, seconds_since(t0));
}

// Opt-in (label large): the whole 2048^3 volume in a 64x64 image (coarse slices, relaxed
// anti-aliasing): every brick is evaluated.
TEST(Volume2048Large, WholeVolumeSmallImage) {
  const auto t0 = std::chrono::steady_clock::now();
  vt::RecordRequest req = request("marschner-lobb:size=2048", 64, 64);
  req.slice_spacing = 64;
  req.max_rear_spacing = 64;
  Scene scene(req);
  const vt::RenderedFrame rf = scene.render(camera(2.5, 1.5, 5.5), 2);
  const FrameCheck fc = check_frame(scene, rf);
  EXPECT_GT(fc.samples, 0u);
  EXPECT_TRUE(image_finite(rf.image));
  std::printf("2048^3 whole view: %llu samples, %llu bricks built, %.2f s\n", (unsigned long long)fc.samples,
              (unsigned long long)scene.volume->bricks_built(), seconds_since(t0));
}
}  // namespace
}  // namespace extremes
