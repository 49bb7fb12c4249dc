// Randomised robustness: small valid files of every kind the formats library reads are mutated (byte
// flips, truncation, insertions, header-line edits) thousands of times; each read must either succeed
// or throw volmem::Error naming the file -- never crash, hang, or throw anything else. Most useful in
// the sanitizer build, where any out-of-bounds read fails the test.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>
#include <random>

#include "image.h"
#include "json_io.h"
#include "memory.pb.h"
#include "report.pb.h"
#include "status.h"
#include "temp_dir.h"
#include "text_config.h"
#include "volume.h"
#include "volume_write.h"

namespace volmem {
namespace {

using testing::TempDir;

std::string mutate(std::string s, std::mt19937_64& rng) {
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    if (s.empty()) {
      s.push_back(static_cast<char>(rng()));
      continue;
    }
    const size_t at = rng() % s.size();
    switch (rng() % 6) {
      case 0: s[at] = static_cast<char>(s[at] ^ (1 << (rng() % 8))); break;  // bit flip
      case 1: s[at] = static_cast<char>(rng()); break;                        // random byte
      case 2: s.resize(at); break;                                            // truncation
      case 3: s.insert(at, 1 + rng() % 3, static_cast<char>(rng())); break;  // insertion
      case 4: s.erase(at, 1 + rng() % 8); break;                              // deletion
      case 5: {                                                               // digits are interesting
        static const char kDigits[] = "0123456789-9";
        s[at] = kDigits[rng() % 12];
        break;
      }
    }
  }
  return s;
}

// Mutates `original` `rounds` times, writes it to `name` and calls `read`; counts the outcomes.
void fuzz(const TempDir& dir, const std::string& name, const std::string& original, int rounds,
          const std::function<void(const std::string&)>& read, uint64_t seed) {
  SCOPED_TRACE(name);
  std::mt19937_64 rng(seed);
  int accepted = 0, refused = 0;
  read(dir.write(name, original));  // the unmutated file must be valid
  for (int i = 0; i < rounds; ++i) {
    // a fresh name per round: rewriting one file in place makes ext4 flush it on every close
    const std::string path = dir.write(std::to_string(i) + "_" + name, mutate(original, rng));
    struct Remove {
      std::string p;
      ~Remove() { std::remove(p.c_str()); }
    } remove_after{path};
    try {
      read(path);
      ++accepted;
    } catch (const Error& e) {
      ++refused;
      ASSERT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      FAIL() << "round " << i << ": not a volmem::Error: " << e.what();
    }
  }
  EXPECT_GT(refused, rounds / 10) << "mutations should mostly be caught";
  ::testing::Test::RecordProperty(name + "_accepted", accepted);
}

void open_and_read(const std::string& path) {
  auto v = open_volume("file:" + path);
  (void)materialise(*v);
}

TEST(Mutation, VolumeReadersNeverCrash) {
  TempDir dir;
  const uint32_t dims[3] = {6, 5, 4};
  std::vector<float> f(120);
  std::vector<uint8_t> u(120);
  for (size_t i = 0; i < 120; ++i) f[i] = float(i) * 0.5f - 7, u[i] = static_cast<uint8_t>(i * 3);
  write_nifti_volume(dir.file("src.nii"), dims, VoxelType::kFloat32, f.data());
  write_nifti_volume(dir.file("src.nii.gz"), dims, VoxelType::kFloat32, f.data());
  write_nrrd_volume(dir.file("src.nrrd"), dims, VoxelType::kFloat32, f.data(), false);
  write_nrrd_volume(dir.file("srcgz.nrrd"), dims, VoxelType::kFloat32, f.data(), true);
  write_den_volume(dir.file("src.den"), dims, u.data(), true);
  fuzz(dir, "m.nii", testing::read_all(dir.file("src.nii")), 400, open_and_read, 1);
  fuzz(dir, "m.nii.gz", testing::read_all(dir.file("src.nii.gz")), 400, open_and_read, 2);
  fuzz(dir, "m.nrrd", testing::read_all(dir.file("src.nrrd")), 400, open_and_read, 3);
  fuzz(dir, "mgz.nrrd", testing::read_all(dir.file("srcgz.nrrd")), 400, open_and_read, 4);
  fuzz(dir, "m.den", testing::read_all(dir.file("src.den")), 400, open_and_read, 5);
}

TEST(Mutation, ImageReadersNeverCrash) {
  TempDir dir;
  Image img = make_image(5, 4);
  for (size_t i = 0; i < img.rgba.size(); ++i) img.rgba[i] = float(i % 7) / 7;
  write_png(dir.file("src.png"), img);
  write_exact_image(dir.file("src.vmimg"), img);
  fuzz(dir, "m.png", testing::read_all(dir.file("src.png")), 300, [](const std::string& p) { read_png(p); }, 6);
  fuzz(dir, "m.vmimg", testing::read_all(dir.file("src.vmimg")), 300, [](const std::string& p) { read_exact_image(p); }, 7);
}

TEST(Mutation, ConfigAndJsonReadersNeverCrash) {
  TempDir dir;
  const std::string config =
      "name: \"paper\"\nclock_mhz: 200\ncache { banks: 3 blocking: false mapper: DENSE }\n"
      "rdram { request_latency_ns: 120 sustained_bandwidth_mbs: 480 }\nprefetch { mode: GEOMETRIC lookahead_slices: 2 }\n";
  fuzz(dir, "m.pbtxt", config, 1500,
       [](const std::string& p) {
         pb::MemoryConfig c;
         read_text_config(p, &c);
       },
       8);
  pb::ReplayReport r;
  r.set_trace("t");
  r.mutable_totals()->set_cycles(12345);
  r.mutable_config()->mutable_cache()->set_banks(3);
  fuzz(dir, "m.json", to_json(r), 1500,
       [](const std::string& p) {
         pb::ReplayReport back;
         read_json_file(p, &back);
       },
       9);
}

}  // namespace
}  // namespace volmem
