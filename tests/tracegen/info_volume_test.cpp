// `tracegen info --volume SPEC`: the volume as tracegen opens it, with the orientation a NIfTI file
// states reported as not applied; a path with commas through the CLI (escaped, also recorded and
// replayed by its spec); exit statuses 2 (bad input) and 4 (I/O failure) from the CLI.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "volume_write.h"

namespace {

namespace fs = std::filesystem;

struct Cli {
  int code;
  std::string out;
};
Cli run(const std::string& bin, const std::string& args) {
  const std::string cmd = bin + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  Cli r{-1, ""};
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}
Cli tracegen(const std::string& args) { return run(VOLMEM_TRACEGEN_BIN, args); }

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

struct Dir {
  fs::path path;
  Dir() {
    std::string t = (fs::temp_directory_path() / "volmem-info-XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
    path = t;
  }
  ~Dir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& n) const { return (path / n).string(); }
};

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::vector<uint8_t> ramp(size_t n) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = uint8_t(i * 7);
  return v;
}

TEST(InfoVolume, NiftiOrientationIsReportedAsIgnored) {
  Dir d;
  const uint32_t dims[3] = {8, 6, 4};
  const auto data = ramp(8 * 6 * 4);
  const double spacing[3] = {0.5, 1, 2};
  volmem::write_nifti_volume(d.file("head.nii"), dims, volmem::VoxelType::kUint8, data.data(), spacing);
  // set qform_code 1 and sform_code 1 with an sform that flips i (R->L)
  std::string bytes;
  {
    std::ifstream in(d.file("head.nii"), std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const int16_t code = 1;
  std::memcpy(&bytes[252], &code, 2);
  std::memcpy(&bytes[254], &code, 2);
  const float srow[3][4] = {{-0.5f, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 2, 0}};
  std::memcpy(&bytes[280], srow, sizeof srow);
  std::ofstream(d.file("oriented.nii"), std::ios::binary) << bytes;

  Cli r = tracegen("info --volume " + quoted("file:" + d.file("oriented.nii")));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "dims:         8x6x4")) << r.out;
  EXPECT_TRUE(has(r.out, "spacing:      0.5x1x2")) << r.out;
  EXPECT_TRUE(has(r.out, "orientation:  NIfTI qform_code 1 (Scanner Anat), sform_code 1 (Scanner Anat)")) << r.out;
  EXPECT_TRUE(has(r.out, "i Right-to-Left")) << r.out;
  EXPECT_TRUE(has(r.out, "ignored: volmem renders voxel axes i, j, k as x, y, z")) << r.out;
  EXPECT_TRUE(has(r.out, "content hash: ")) << r.out;
  r = tracegen("info --json --volume " + quoted("file:" + d.file("oriented.nii")));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"orientation_applied\": false")) << r.out;
  EXPECT_TRUE(has(r.out, "\"dims\": [8, 6, 4]")) << r.out;
  r = tracegen("info --volume " + quoted("file:" + d.file("head.nii")));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "qform_code 0 (Unknown), sform_code 0 (Unknown): no orientation given")) << r.out;
  r = tracegen("info --volume marschner-lobb:size=16");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "orientation:  none (procedural")) << r.out;
}

TEST(InfoVolume, CommaInAPathThroughTheCli) {
  Dir d;
  const uint32_t dims[3] = {8, 8, 8};
  const auto data = ramp(512);
  volmem::write_den_volume(d.file("scan,v2.den"), dims, data.data());
  const std::string spec = "file:" + d.file("scan\\,v2.den");
  Cli r = tracegen("info --volume " + quoted(spec));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "dims:         8x8x8")) << r.out;
  // recorded, the spec (escape included) is what the trace keeps; data-mode replay reopens it
  const std::string trace = d.file("t.trace");
  r = tracegen("record --volume " + quoted(spec) + " --path orbit:frames=1 --image 16x16 --quiet --out " + quoted(trace));
  ASSERT_EQ(r.code, 0) << r.out;
  r = run(VOLMEM_REPLAY_BIN, "run " + quoted(trace) + " --config " + quoted(std::string(VOLMEM_SOURCE_DIR) +
                                                                          "/configs/memory/paper.pbtxt") +
                                 " --fidelity data --quiet --report " + quoted(d.file("r.json")));
  EXPECT_EQ(r.code, 0) << r.out;
  // unescaped: bad input, exit 2, the message says how to write the comma
  r = tracegen("info --volume " + quoted("file:" + d.file("scan,v2.den")));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r.out, "a comma in a path is written \\,")) << r.out;
}

TEST(InfoVolume, ExitStatusBadInputVersusIo) {
  Dir d;
  Cli r = tracegen("info --volume " + quoted("file:" + d.file("missing.nii")));
  EXPECT_EQ(r.code, 2) << "a missing input is bad input: " << r.out;
  EXPECT_TRUE(has(r.out, "error: ")) << r.out;
  r = tracegen("info");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_TRUE(has(r.out, "give a trace file or --volume SPEC")) << r.out;
  // an I/O failure: writing into a full device (a private node: mknod needs CAP_MKNOD)
  if (::mknod(d.file("full").c_str(), S_IFCHR | 0666, makedev(1, 7)) != 0)
    GTEST_SKIP() << "cannot create a device node here (mknod: " << std::strerror(errno) << "); exit 4 not tried";
  r = tracegen("record --volume marschner-lobb:size=16 --path orbit:frames=1 --image 16x16 --quiet --out " +
               quoted(d.file("full")));
  EXPECT_EQ(r.code, 4) << "a full device is an I/O failure: " << r.out;
  EXPECT_TRUE(has(r.out, "No space left on device")) << r.out;
}

}  // namespace
