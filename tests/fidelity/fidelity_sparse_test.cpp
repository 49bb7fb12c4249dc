// Model only what a scene requires (DESIGN §4): a walk-through that sees a small corner of a 2048^3
// procedural volume replays with the sparse mapper in memory far below the dense mapping table, and
// data mode evaluates the procedural volume per sub-cube on demand (never materialises 16 GiB).
// Each replay runs in a forked child so that its peak resident set (wait4's ru_maxrss) is its own.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "replay.h"
#include "synthetic_scene.h"
#include "trace_io.h"

namespace volmem {
namespace {

namespace fs = std::filesystem;
const uint32_t kEdge = 2048;

// Runs fn in a child process; returns the child's peak RSS in bytes, or 0 if it failed.
template <class Fn>
uint64_t peak_rss_of_child(Fn&& fn) {
  std::fflush(stdout);
  pid_t pid = ::fork();
  if (pid == 0) {
    int rc = 1;
    try {
      rc = fn() ? 0 : 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "child: %s\n", e.what());
    }
    std::fflush(nullptr);
    ::_exit(rc);
  }
  int status = 0;
  struct rusage usage {};
  if (::wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return 0;
  return uint64_t(usage.ru_maxrss) * 1024;  // Linux reports KiB
}

uint64_t own_rss_bytes() {
  struct rusage usage {};
  ::getrusage(RUSAGE_SELF, &usage);
  return uint64_t(usage.ru_maxrss) * 1024;
}

class SparseWalkThrough : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = std::make_unique<volmem::testing::TempDir>();
    dir_ = tmp_->path();
    trace_ = (dir_ / "walk2048.vtr").string();
    // Inside the volume near one corner, looking along a corridor, seeing 40 voxels deep.
    std::vector<testscene::SyntheticCamera> cams;
    for (int f = 0; f < 2; ++f) {
      testscene::SyntheticCamera c;
      c.perspective = true;
      c.eye[0] = 100 + 8 * f; c.eye[1] = 120; c.eye[2] = 140;
      c.look_at[0] = 200 + 8 * f; c.look_at[1] = 130; c.look_at[2] = 160;
      c.fov_deg = 60;
      c.width = c.height = 32;
      c.far = 40;
      cams.push_back(c);
    }
    const uint32_t dims[3] = {kEdge, kEdge, kEdge};
    samples_ = testscene::write_synthetic_trace(trace_, "marschner-lobb:size=2048", dims, 4, cams);
  }
  static void TearDownTestSuite() { tmp_.reset(); }

  static pb::MemoryConfig config(const char* mapper) {
    return replay::load_memory_config((fs::path(VOLMEM_SOURCE_DIR) / "configs" / "memory" / "paper.pbtxt").string(),
                                      {std::string("cache.mapper=") + mapper, "prefetch.mode=ORACLE"});
  }

  static uint64_t replay_rss(const char* mapper, replay::Fidelity level, pb::FrameStats* totals = nullptr) {
    // The report travels back through a pipe-free route: the child writes it to a file.
    const std::string out = (dir_ / (std::string(mapper) + "-" + replay::fidelity_name(level) + ".pb")).string();
    uint64_t rss = peak_rss_of_child([&] {
      TraceReader reader(trace_);
      replay::ReplayOptions o;
      o.fidelity = level;
      o.threads = 1;
      pb::ReplayReport r = replay::run_replay(reader, config(mapper), o);
      std::string bytes = r.SerializeAsString();
      FILE* f = std::fopen(out.c_str(), "wb");
      return f && std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() && std::fclose(f) == 0;
    });
    if (totals && rss) {
      pb::ReplayReport r;
      FILE* f = std::fopen(out.c_str(), "rb");
      std::string bytes;
      char buf[65536];
      for (size_t k; f && (k = std::fread(buf, 1, sizeof buf, f)) > 0;) bytes.append(buf, k);
      if (f) std::fclose(f);
      r.ParseFromString(bytes);
      *totals = r.totals();
      last_sram_ = r.sram();
    }
    return rss;
  }

  static inline std::unique_ptr<volmem::testing::TempDir> tmp_;
  static inline fs::path dir_;
  static inline std::string trace_;
  static inline uint64_t samples_ = 0;
  static inline pb::SramCost last_sram_;
};

// The dense table has one entry per sub-cube: (2048/4)^3 = 134M entries; even at one byte per entry
// it would need 128 MiB. The sparse replay of a scene touching a few thousand sub-cubes must stay far
// below that (and below 1/4 of it, whatever the build, sanitizers included).
TEST_F(SparseWalkThrough, SparseMapperMemoryFarBelowDenseTable) {
#if defined(__SANITIZE_ADDRESS__)
  // Peak RSS under AddressSanitizer is its shadow memory and quarantine, not the replay's state.
  GTEST_SKIP() << "peak RSS is not the program's own under AddressSanitizer (the Release run checks it)";
#endif
  ASSERT_GT(samples_, 10000u);
  pb::FrameStats totals;
  const uint64_t base = own_rss_bytes();
  const uint64_t sparse = replay_rss("SPARSE", replay::Fidelity::kTiming, &totals);
  ASSERT_GT(sparse, 0u) << "sparse replay failed";
  const uint64_t entries = uint64_t(kEdge / 4) * (kEdge / 4) * (kEdge / 4);
  EXPECT_EQ(last_sram_.mapper_entries(), entries);
  EXPECT_GT(totals.subcubes_touched(), 100u);
  EXPECT_LT(totals.subcubes_touched() * 1000, entries) << "the scene must touch a small part of the volume";
  std::printf("2048^3 walk-through: %llu samples, %llu sub-cubes touched of %llu; peak RSS sparse %.1f MiB "
              "(test process before fork %.1f MiB); dense table >= %.1f MiB at 1 byte/entry\n",
              (unsigned long long)totals.samples(), (unsigned long long)totals.subcubes_touched(),
              (unsigned long long)entries, sparse / 1048576.0, base / 1048576.0, entries / 1048576.0);
  EXPECT_LT(sparse, entries / 4) << "sparse mapper replay used " << sparse << " bytes";
}

// Data mode reads voxels from the procedural volume one sub-cube at a time as fills arrive: the 2048^3
// volume (16 GiB of 16-bit voxels) is never materialised.
TEST_F(SparseWalkThrough, DataModeEvaluatesProceduralVolumeOnDemand) {
  pb::FrameStats totals;
  const uint64_t rss = replay_rss("SPARSE", replay::Fidelity::kData, &totals);
  ASSERT_GT(rss, 0u) << "data-mode replay failed";
  std::printf("2048^3 walk-through, data mode: peak RSS %.1f MiB (volume would be %.0f MiB)\n", rss / 1048576.0,
              double(kEdge) * kEdge * kEdge * 2 / 1048576.0);
  EXPECT_EQ(totals.samples(), samples_);
  EXPECT_LT(rss, uint64_t(512) << 20);
}

#ifdef VOLMEM_FIDELITY_LARGE
// Opt-in (label large, a separate binary): the dense mapper really allocates its table, so the
// measured peak memory of the same replay differs by about the table size.
TEST_F(SparseWalkThrough, LargeDenseMapperPeakMemory) {
  const uint64_t sparse = replay_rss("SPARSE", replay::Fidelity::kTiming);
  const uint64_t dense = replay_rss("DENSE", replay::Fidelity::kTiming);
  ASSERT_GT(sparse, 0u);
  ASSERT_GT(dense, 0u);
  std::printf("2048^3 walk-through peak RSS: sparse %.1f MiB, dense %.1f MiB\n", sparse / 1048576.0, dense / 1048576.0);
  EXPECT_GT(dense, 8 * sparse);
}
#endif

}  // namespace
}  // namespace volmem
