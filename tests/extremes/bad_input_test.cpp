// Bad input (issue 7 item 6): for every file type the tools read — traces, volumes (raw, NRRD, NIfTI
// .nii and .nii.gz, VolPack .den), memory configs, camera paths, transfer functions, reports given to
// `analysis compare`, sweep directories given to `analysis collect` — a table of malformed inputs
// (truncated, wrong type, out-of-range, unknown field, empty, a directory, a missing file, noise), each
// run through the real CLI binary. Each must exit with status 2 (never a crash: >= 128), print exactly
// one line "error: ..." that names the file, and leave no --out file behind.
#include <zlib.h>

#include <functional>

#include "extremes_util.h"
#include "json_io.h"
#include "report.pb.h"
#include "volume_write.h"

namespace extremes {
namespace {

struct BadCase {
  std::string name;
  std::function<std::string(const TempDir&)> make;  // writes the malformed input, returns its path
  std::string must_mention;                         // text the error must contain besides the path ("" = none)
};
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

// Writes nothing: the path of a file that does not exist.
std::string missing(const TempDir& d, const std::string& name) { return d.file(name); }
std::string directory(const TempDir& d, const std::string& name) {
  fs::create_directories(d.file(name));
  return d.file(name);
}
std::string noise(size_t bytes, uint32_t seed) {
  std::string s(bytes, '\0');
  uint32_t x = seed;
  for (char& c : s) {
    x = x * 1664525u + 1013904223u;
    c = char(x >> 24);
  }
  return s;
}

// max_error_lines > 1: a sweep reports damage found while replaying once per failed point (one line each,
// each naming the file) plus its summary line.
void expect_clean_refusal(const std::vector<std::string>& argv, const std::string& file, const std::string& mention,
                          const std::string& forbidden_output = "", size_t max_error_lines = 1) {
  const CliResult r = run_cli(argv);
  EXPECT_LT(r.exit_code, 128) << "crashed: " << r.output;
  EXPECT_EQ(r.exit_code, 2) << r.output;
  std::vector<std::string> lines;
  std::istringstream in(r.output);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) lines.push_back(l);
  if (max_error_lines > 1) {
    ASSERT_GE(lines.size(), 1u);
    ASSERT_LE(lines.size(), max_error_lines + 1) << r.output;
    std::vector<std::string> errors;
    for (const std::string& l : lines)
      if (l.rfind("error: ", 0) == 0) errors.push_back(l);
    ASSERT_GE(errors.size(), 1u) << r.output;
    ASSERT_LE(errors.size(), max_error_lines) << r.output;
    lines = {errors[0]};
  }
  ASSERT_EQ(lines.size(), 1u) << "expected one error line, got:\n" << r.output;
  EXPECT_EQ(lines[0].rfind("error: ", 0), 0u) << lines[0];
  // The file is named (as given, or by its base name when a tool reports a derived path).
  const bool named = lines[0].find(file) != std::string::npos ||
                     lines[0].find(fs::path(file).filename().string()) != std::string::npos;
  EXPECT_TRUE(named) << "the error does not name " << file << ": " << lines[0];
  if (!mention.empty()) {
    EXPECT_NE(lines[0].find(mention), std::string::npos) << "expected '" << mention << "' in: " << lines[0];
  }
  if (!forbidden_output.empty()) {
    EXPECT_FALSE(fs::exists(forbidden_output)) << "a failed run left " << forbidden_output;
    for (const std::string& f : files_with_prefix(fs::path(forbidden_output).parent_path(),
                                                  fs::path(forbidden_output).filename().string()))
      ADD_FAILURE() << "a failed run left " << f;
  }
}

// A small valid trace and report, shared by the cases that need a good file next to the bad one.
struct Fixture {
  TempDir dir;
  std::string trace, report;
  Fixture() {
    trace = dir.file("good.trace");
    CliResult r = run_cli({kTracegen, "record", "--volume", "marschner-lobb:size=16", "--path", "orbit:frames=2",
                           "--image", "16x16", "--out", trace, "--quiet"});
    if (r.exit_code != 0) throw std::runtime_error("fixture trace: " + r.output);
    report = dir.file("good.json");
    r = run_cli({kReplay, "run", trace, "--config", memory_config("paper"), "--report", report, "--quiet"});
    if (r.exit_code != 0) throw std::runtime_error("fixture report: " + r.output);
  }
  static Fixture& get() {
    static Fixture f;
    return f;
  }
};

// Offset of the first payload byte of the first chunk of the given kind (FORMAT.md §4: 48-byte chunk
// headers from offset 16, kind at +4, stored_length at +16).
size_t payload_offset(const std::string& bytes, uint8_t kind) {
  size_t at = 16;
  while (at + 48 <= bytes.size()) {
    uint64_t stored = 0;
    std::memcpy(&stored, bytes.data() + at + 16, 8);
    if (uint8_t(bytes[at + 4]) == kind) return at + 48;
    at += 48 + stored;
  }
  throw std::runtime_error("no chunk of that kind");
}

std::string patched(const std::string& bytes, size_t offset, const std::string& with) {
  std::string s = bytes;
  s.replace(offset, with.size(), with);
  return s;
}

// ------------------------------------------------------------------------------------------ traces

std::vector<BadCase> trace_cases() {
  auto good = [] { return read_all(Fixture::get().trace); };
  return {
      {"empty", [](const TempDir& d) { return d.write("empty.trace", ""); }, ""},
      {"directory", [](const TempDir& d) { return directory(d, "dir.trace"); }, ""},
      {"missing", [](const TempDir& d) { return missing(d, "missing.trace"); }, ""},
      {"noise", [](const TempDir& d) { return d.write("noise.trace", noise(5000, 1)); }, ""},
      {"header_only", [good](const TempDir& d) { return d.write("head.trace", good().substr(0, 16)); }, ""},
      {"truncated_half", [good](const TempDir& d) { const std::string g = good(); return d.write("half.trace", g.substr(0, g.size() / 2)); }, ""},
      {"truncated_footer", [good](const TempDir& d) { const std::string g = good(); return d.write("foot.trace", g.substr(0, g.size() - 7)); }, ""},
      {"wrong_magic", [good](const TempDir& d) { return d.write("magic.trace", patched(good(), 1, "XXX")); }, "magic"},
      {"future_major", [good](const TempDir& d) { return d.write("major.trace", patched(good(), 8, std::string("\x02\x00", 2))); }, "major"},
      {"incompatible_flag", [good](const TempDir& d) { return d.write("flag.trace", patched(good(), 12, std::string("\x00\x00\x01\x00", 4))); }, ""},
      // bad checksums in chunks every tool here reads: the header, frame 0's sub-cube and voxel streams
      // (each tool decodes only the streams it needs, so both streams are damaged)
      {"flipped_header_payload_byte", [good](const TempDir& d) { std::string g = good(); g[payload_offset(g, 1) + 5] ^= 0x40; return d.write("fliph.trace", g); }, ""},
      {"flipped_subcube_payload_byte", [good](const TempDir& d) {
         std::string g = good();
         const size_t sub = payload_offset(g, 3), vox = payload_offset(g, 4);
         g[sub + 3] ^= 0x01;
         g[vox + 7] ^= 0x01;
         return d.write("flips.trace", g); }, ""},
      {"flipped_chunk_length", [good](const TempDir& d) {
         std::string g = good();
         const size_t sub = payload_offset(g, 3), vox = payload_offset(g, 4);
         g[sub - 48 + 16 + 1] ^= 0x10;
         g[vox - 48 + 16 + 1] ^= 0x10;
         return d.write("flipl.trace", g); }, ""},
      {"wrong_type_text", [](const TempDir& d) { return d.write("text.trace", "unit_count: 8\n"); }, ""},
      {"wrong_type_json_report", [](const TempDir& d) { return d.write("rep.trace", read_all(Fixture::get().report)); }, ""},
  };
}

class BadTrace : public ::testing::TestWithParam<BadCase> {};
TEST_P(BadTrace, EveryToolRefusesIt) {
  TempDir d;
  const std::string path = GetParam().make(d);
  const std::string& mention = GetParam().must_mention;
  {
    SCOPED_TRACE("replay run");
    expect_clean_refusal({kReplay, "run", path, "--config", memory_config("paper"), "--report", d.file("r.json"), "--quiet"},
                         path, mention, d.file("r.json"));
  }
  {
    SCOPED_TRACE("replay run --fidelity subcube");
    expect_clean_refusal({kReplay, "run", path, "--config", memory_config("paper"), "--fidelity", "subcube", "--quiet"},
                         path, mention);
  }
  {
    SCOPED_TRACE("replay run --fidelity analytic");
    const std::vector<std::string> analytic = {kReplay, "run", path, "--config", memory_config("paper"), "--fidelity",
                                               "analytic", "--quiet"};
    if (GetParam().name == "flipped_subcube_payload_byte") {
      // The analytic level reads only FRAME_INFO and checks the other chunks by their headers, not
      // their payloads (its work must not grow with the frame's samples): a damaged stream payload
      // cannot change its estimate, which must equal the intact trace's.
      std::vector<std::string> damaged = analytic, intact = analytic;
      damaged.insert(damaged.end(), {"--json", d.file("damaged.json")});
      intact[2] = Fixture::get().trace;
      intact.insert(intact.end(), {"--json", d.file("intact.json")});
      ASSERT_EQ(run_cli(damaged).exit_code, 0);
      ASSERT_EQ(run_cli(intact).exit_code, 0);
      volmem::pb::ReplayReport a, b;
      volmem::read_json_file(d.file("damaged.json"), &a);
      volmem::read_json_file(d.file("intact.json"), &b);
      EXPECT_EQ(a.totals().cycles(), b.totals().cycles());
      EXPECT_EQ(a.totals().subcube_fills(), b.totals().subcube_fills());
      EXPECT_GT(a.totals().cycles(), 0u);
    } else {
      expect_clean_refusal(analytic, path, mention);
    }
  }
  {
    SCOPED_TRACE("tracegen export");
    expect_clean_refusal({kTracegen, "export", path, "--out", d.file("x.din")}, path, mention, d.file("x.din"));
  }
  {
    SCOPED_TRACE("analysis sweep");
    expect_clean_refusal({kAnalysis, "sweep", "--trace", path, "--config", memory_config("paper"), "--vary",
                          "cache.banks=2,3", "--out", d.file("sweep"), "--quiet"},
                         path, mention, "", 2);
  }
}

// ----------------------------------------------------------------------------------------- volumes

std::string nifti_bytes(const uint32_t dims[3]) {
  TempDir t;
  std::vector<uint8_t> data(size_t(dims[0]) * dims[1] * dims[2], 100);
  volmem::write_nifti_volume(t.file("v.nii"), dims, volmem::VoxelType::kUint8, data.data());
  return read_all(t.file("v.nii"));
}
const uint32_t kDims8[3] = {8, 8, 8};

std::vector<BadCase> volume_cases() {
  return {
      // raw
      {"raw_missing_dims", [](const TempDir& d) { return d.write("a.raw", std::string(512, 'x')) + ",type=uint8"; }, "dims"},
      {"raw_too_short", [](const TempDir& d) { return d.write("b.raw", std::string(100, 'x')) + ",dims=8x8x8,type=uint8"; }, ""},
      {"raw_unknown_type", [](const TempDir& d) { return d.write("c.raw", std::string(512, 'x')) + ",dims=8x8x8,type=complex"; }, "type"},
      {"raw_zero_dim", [](const TempDir& d) { return d.write("z.raw", std::string(512, 'x')) + ",dims=8x0x8,type=uint8"; }, ""},
      {"raw_out_of_range_dim", [](const TempDir& d) { return d.write("o.raw", std::string(512, 'x')) + ",dims=99999x8x8,type=uint8"; }, ""},
      {"raw_unknown_key", [](const TempDir& d) { return d.write("k.raw", std::string(512, 'x')) + ",dims=8x8x8,type=uint8,colour=red"; }, "colour"},
      {"raw_empty", [](const TempDir& d) { return d.write("e.raw", "") + ",dims=8x8x8,type=uint8"; }, ""},
      {"raw_directory", [](const TempDir& d) { return directory(d, "d.raw") + ",dims=8x8x8,type=uint8"; }, ""},
      {"raw_missing", [](const TempDir& d) { return missing(d, "m.raw") + ",dims=8x8x8,type=uint8"; }, ""},
      // NRRD
      {"nrrd_sizes_short", [](const TempDir& d) { return d.write("a.nrrd", "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 4\nencoding: raw\n\n"); }, ""},
      {"nrrd_data_short", [](const TempDir& d) { return d.write("b.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: raw\n\nabc"); }, ""},
      {"nrrd_wrong_type", [](const TempDir& d) { return d.write("c.nrrd", "NRRD0004\ntype: block\nblock size: 3\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" + std::string(24, 'x')); }, ""},
      {"nrrd_dimension_4", [](const TempDir& d) { return d.write("f.nrrd", "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 2 2 2 2\nencoding: raw\n\n" + std::string(16, 'x')); }, ""},
      {"nrrd_unknown_field", [](const TempDir& d) { return d.write("u.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nfrobnicate: yes\nencoding: raw\n\n" + std::string(8, 'x')); }, ""},
      {"nrrd_noise", [](const TempDir& d) { return d.write("n.nrrd", noise(300, 2)); }, ""},
      {"nrrd_empty", [](const TempDir& d) { return d.write("e.nrrd", ""); }, ""},
      {"nrrd_gzip_truncated", [](const TempDir& d) {
         TempDir t;
         std::vector<uint8_t> v(4096, 7);
         const uint32_t dims[3] = {16, 16, 16};
         volmem::write_nrrd_volume(t.file("g.nrrd"), dims, volmem::VoxelType::kUint8, v.data(), true);
         const std::string g = read_all(t.file("g.nrrd"));
         return d.write("g.nrrd", g.substr(0, g.size() - 20)); }, ""},
      // NIfTI
      {"nii_empty", [](const TempDir& d) { return d.write("e.nii", ""); }, ""},
      {"nii_header_truncated", [](const TempDir& d) { return d.write("h.nii", nifti_bytes(kDims8).substr(0, 200)); }, ""},
      {"nii_data_truncated", [](const TempDir& d) { const std::string n = nifti_bytes(kDims8); return d.write("t.nii", n.substr(0, n.size() - 100)); }, ""},
      {"nii_dim0_out_of_range", [](const TempDir& d) { return d.write("r.nii", patched(nifti_bytes(kDims8), 40, std::string("\x09\x00", 2))); }, ""},
      {"nii_negative_dim", [](const TempDir& d) { return d.write("g.nii", patched(nifti_bytes(kDims8), 42, std::string("\xf8\xff", 2))); }, ""},
      {"nii_wrong_magic", [](const TempDir& d) { return d.write("m.nii", patched(nifti_bytes(kDims8), 344, "xyz")); }, ""},
      {"nii_directory", [](const TempDir& d) { return directory(d, "dir.nii"); }, ""},
      {"nii_missing", [](const TempDir& d) { return missing(d, "missing.nii"); }, ""},
      {"nii_gz_noise", [](const TempDir& d) { return d.write("n.nii.gz", noise(200, 3)); }, ""},
      {"nii_gz_truncated", [](const TempDir& d) { const std::string z = volmem::gzip_bytes(nifti_bytes(kDims8)); return d.write("t.nii.gz", z.substr(0, z.size() / 2)); }, ""},
      {"nii_gz_data_short", [](const TempDir& d) { const std::string n = nifti_bytes(kDims8); return d.write("s.nii.gz", volmem::gzip_bytes(n.substr(0, n.size() - 64))); }, ""},
      {"nii_gz_empty", [](const TempDir& d) { return d.write("e.nii.gz", ""); }, ""},
      // VolPack .den
      {"den_empty", [](const TempDir& d) { return d.write("e.den", ""); }, ""},
      {"den_truncated", [](const TempDir& d) {
         TempDir t;
         std::vector<uint8_t> v(512, 9);
         volmem::write_den_volume(t.file("v.den"), kDims8, v.data());
         const std::string s = read_all(t.file("v.den"));
         return d.write("t.den", s.substr(0, s.size() - 50)); }, ""},
      {"den_header_only", [](const TempDir& d) {
         TempDir t;
         std::vector<uint8_t> v(512, 9);
         volmem::write_den_volume(t.file("v.den"), kDims8, v.data());
         return d.write("h.den", read_all(t.file("v.den")).substr(0, 10)); }, ""},
      {"den_noise", [](const TempDir& d) { return d.write("n.den", noise(1000, 4)); }, ""},
      {"den_directory", [](const TempDir& d) { return directory(d, "d.den"); }, ""},
      {"unknown_extension", [](const TempDir& d) { return d.write("v.xyz", "data"); }, ""},
  };
}

class BadVolume : public ::testing::TestWithParam<BadCase> {};
TEST_P(BadVolume, RecordRefusesAndLeavesNoTrace) {
  TempDir d;
  const std::string spec = GetParam().make(d);
  const std::string file = spec.substr(0, spec.find(','));
  const std::string out = d.file("out.trace");
  expect_clean_refusal({kTracegen, "record", "--volume", "file:" + spec, "--path", "orbit:frames=1", "--image", "8x8",
                        "--out", out, "--quiet"},
                       file, GetParam().must_mention, out);
}

// ------------------------------------------------------------------------------- memory configs

std::vector<BadCase> config_cases() {
  return {
      {"unknown_field", [](const TempDir& d) { return d.write("u.pbtxt", "unit_count: 8\nno_such_field: 3\n"); }, "no_such_field"},
      {"truncated", [](const TempDir& d) { return d.write("t.pbtxt", "rdram { request_latency_ns: -5 "); }, ""},
      {"truncated_wrong_field", [](const TempDir& d) { return d.write("w.pbtxt", "rdram { latency_ns: -5 "); }, "latency_ns"},
      {"wrong_type_string", [](const TempDir& d) { return d.write("s.pbtxt", "clock_mhz: \"fast\"\n"); }, "clock_mhz"},
      {"wrong_type_message", [](const TempDir& d) { return d.write("m.pbtxt", "cache: 3\n"); }, "cache"},
      {"wrong_enum", [](const TempDir& d) { return d.write("e.pbtxt", "prefetch { mode: PSYCHIC }\n"); }, "PSYCHIC"},
      {"out_of_range_banks", [](const TempDir& d) { return d.write("b.pbtxt", "cache { banks: 1 }\n"); }, "cache.banks"},
      {"out_of_range_negative_uint", [](const TempDir& d) { return d.write("n.pbtxt", "pipelines: -2\n"); }, "pipelines"},
      {"out_of_range_uint32_overflow", [](const TempDir& d) { return d.write("o.pbtxt", "subcube_edge: 99999999999\n"); }, "subcube_edge"},
      {"out_of_range_latency", [](const TempDir& d) { return d.write("l.pbtxt", "rdram { request_latency_ns: -5 }\n"); }, "request_latency_ns"},
      {"nan_clock", [](const TempDir& d) { return d.write("c.pbtxt", "clock_mhz: nan\n"); }, "clock_mhz"},
      {"inf_bandwidth", [](const TempDir& d) { return d.write("i.pbtxt", "rdram { peak_bandwidth_mbs: inf sustained_bandwidth_mbs: inf }\n"); }, "bandwidth"},
      {"odd_n", [](const TempDir& d) { return d.write("n3.pbtxt", "subcube_edge: 3\n"); }, "subcube_edge"},
      {"noise", [](const TempDir& d) { return d.write("x.pbtxt", noise(400, 5)); }, ""},
      {"directory", [](const TempDir& d) { return directory(d, "dir.pbtxt"); }, ""},
      {"missing", [](const TempDir& d) { return missing(d, "missing.pbtxt"); }, ""},
  };
}

class BadMemoryConfig : public ::testing::TestWithParam<BadCase> {};
TEST_P(BadMemoryConfig, ReplayAndSweepRefuseIt) {
  TempDir d;
  const std::string path = GetParam().make(d);
  const std::string& trace = Fixture::get().trace;
  {
    SCOPED_TRACE("replay run");
    expect_clean_refusal({kReplay, "run", trace, "--config", path, "--report", d.file("r.json"), "--quiet"}, path,
                         GetParam().must_mention, d.file("r.json"));
  }
  {
    SCOPED_TRACE("replay describe-config");
    expect_clean_refusal({kReplay, "describe-config", path}, path, GetParam().must_mention);
  }
  {
    SCOPED_TRACE("analysis sweep");
    expect_clean_refusal({kAnalysis, "sweep", "--trace", trace, "--config", path, "--vary", "prefetch.lookahead_slices=1,2", "--out",
                          d.file("sweep"), "--quiet"},
                         path, GetParam().must_mention);
    EXPECT_TRUE(!fs::exists(d.file("sweep/points")) || fs::is_empty(d.file("sweep/points")));
  }
}

// An empty memory config is valid: every field takes its documented default.
TEST(MemoryConfigEmpty, MeansAllDefaults) {
  TempDir d;
  const std::string path = d.write("empty.pbtxt", "");
  const CliResult r = run_cli({kReplay, "run", Fixture::get().trace, "--config", path, "--quiet"});
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

// Overrides on the command line are checked like file fields.
TEST(MemoryConfigOverride, UnknownAndBadOverridesAreRefused) {
  for (const std::string& set : {std::string("cache.nonsense=3"), std::string("cache.banks=many"),
                                 std::string("cache.banks=1"), std::string("rdram=5")}) {
    SCOPED_TRACE(set);
    expect_clean_refusal({kReplay, "run", Fixture::get().trace, "--config", memory_config("paper"), "--set", set, "--quiet"},
                         set.substr(0, set.find('=')), "");
  }
}

// ---------------------------------------------------------------------------------- camera paths

std::vector<BadCase> path_cases() {
  const std::string key = "keys { time: 0 camera { position { z: 3 } } }\n";
  return {
      {"empty", [](const TempDir& d) { return d.write("empty.pbtxt", ""); }, ""},
      {"unknown_field", [](const TempDir& d) { return d.write("u.pbtxt", "frames: 2\norbit { radius: 3 wobble: 1 }\n"); }, "wobble"},
      {"truncated", [](const TempDir& d) { return d.write("t.pbtxt", "frames: 2\norbit { radius: 3 "); }, ""},
      {"wrong_type", [](const TempDir& d) { return d.write("w.pbtxt", "frames: \"many\"\norbit {}\n"); }, "frames"},
      {"zero_frames", [](const TempDir& d) { return d.write("z.pbtxt", "frames: 0\norbit {}\n"); }, "frames"},
      {"fov_out_of_range", [](const TempDir& d) { return d.write("f.pbtxt", "frames: 1\norbit { fov_deg: 200 }\n"); }, "fov_deg"},
      {"elevation_pole", [](const TempDir& d) { return d.write("e.pbtxt", "frames: 1\norbit { elevation_deg: 90 }\n"); }, "elevation"},
      {"negative_radius", [](const TempDir& d) { return d.write("r.pbtxt", "frames: 1\norbit { radius: -1 }\n"); }, "radius"},
      {"one_keyframe", [key](const TempDir& d) { return d.write("k.pbtxt", "frames: 2\nfly { " + key + "}\n"); }, "keys"},
      {"times_not_increasing", [key](const TempDir& d) { return d.write("i.pbtxt", "frames: 2\nfly { " + key + key + "}\n"); }, "time"},
      {"key_without_position", [key](const TempDir& d) { return d.write("p.pbtxt", "frames: 2\nfly { " + key + "keys { time: 1 camera { fov_deg: 30 } } }\n"); }, "position"},
      {"near_zero", [key](const TempDir& d) { return d.write("n.pbtxt", "frames: 2\nfly { " + key + "keys { time: 1 camera { position { z: 2 } near: 0 } } }\n"); }, "near"},
      {"nan_position", [key](const TempDir& d) { return d.write("x.pbtxt", "frames: 2\nfly { " + key + "keys { time: 1 camera { position { z: nan } } } }\n"); }, "position"},
      {"noise", [](const TempDir& d) { return d.write("noise.pbtxt", noise(300, 6)); }, ""},
      {"directory", [](const TempDir& d) { return directory(d, "dir.pbtxt"); }, ""},
      {"missing", [](const TempDir& d) { return missing(d, "missing.pbtxt"); }, ""},
  };
}

class BadCameraPath : public ::testing::TestWithParam<BadCase> {};
TEST_P(BadCameraPath, RecordRefusesAndLeavesNoTrace) {
  TempDir d;
  const std::string path = GetParam().make(d);
  const std::string out = d.file("out.trace");
  expect_clean_refusal({kTracegen, "record", "--volume", "marschner-lobb:size=8", "--path", path, "--image", "8x8", "--out",
                        out, "--quiet"},
                       path, GetParam().must_mention, out);
}

// ----------------------------------------------------------------------------- transfer functions

std::vector<BadCase> transfer_cases() {
  const std::string p0 = "points { value: 0 alpha: 0 }\n", p1 = "points { value: 1 alpha: 1 }\n";
  return {
      {"empty", [](const TempDir& d) { return d.write("empty.pbtxt", ""); }, "points"},
      {"one_point", [p0](const TempDir& d) { return d.write("one.pbtxt", p0); }, "points"},
      {"unknown_field", [p0, p1](const TempDir& d) { return d.write("u.pbtxt", p0 + p1 + "gamma: 2\n"); }, "gamma"},
      {"truncated", [p0](const TempDir& d) { return d.write("t.pbtxt", p0 + "points { value: 1 alp"); }, ""},
      {"wrong_type", [p0](const TempDir& d) { return d.write("w.pbtxt", p0 + "points { value: \"high\" }\n"); }, "value"},
      {"alpha_out_of_range", [p0](const TempDir& d) { return d.write("a.pbtxt", p0 + "points { value: 1 alpha: 2 }\n"); }, "alpha"},
      {"value_out_of_range", [p1](const TempDir& d) { return d.write("v.pbtxt", "points { value: -1 }\n" + p1); }, "value"},
      {"unsorted", [p0, p1](const TempDir& d) { return d.write("s.pbtxt", p1 + p0); }, "sorted"},
      {"nan_colour", [p0](const TempDir& d) { return d.write("c.pbtxt", p0 + "points { value: 1 r: nan }\n"); }, "r"},
      {"noise", [](const TempDir& d) { return d.write("noise.pbtxt", noise(300, 7)); }, ""},
      {"directory", [](const TempDir& d) { return directory(d, "dir.pbtxt"); }, ""},
      {"missing", [](const TempDir& d) { return missing(d, "missing.pbtxt"); }, ""},
  };
}

class BadTransfer : public ::testing::TestWithParam<BadCase> {};
TEST_P(BadTransfer, RecordAndRenderRefuseIt) {
  TempDir d;
  const std::string path = GetParam().make(d);
  const std::string out = d.file("out.trace");
  expect_clean_refusal({kTracegen, "record", "--volume", "marschner-lobb:size=8", "--path", "orbit:frames=1", "--transfer",
                        path, "--image", "8x8", "--out", out, "--quiet"},
                       path, GetParam().must_mention, out);
  expect_clean_refusal({kTracegen, "render", "--volume", "marschner-lobb:size=8", "--path", "orbit:frames=1", "--transfer",
                        path, "--image", "8x8", "--png-dir", d.file("png"), "--quiet"},
                       path, GetParam().must_mention);
}

// ------------------------------------------------------------------------------------- reports

std::vector<BadCase> report_cases() {
  auto good = [] { return read_all(Fixture::get().report); };
  return {
      {"empty", [](const TempDir& d) { return d.write("empty.json", ""); }, ""},
      {"truncated", [good](const TempDir& d) { const std::string g = good(); return d.write("t.json", g.substr(0, g.size() / 2)); }, ""},
      {"not_a_report", [](const TempDir& d) { return d.write("o.json", "{}"); }, ""},
      {"json_array", [](const TempDir& d) { return d.write("a.json", "[1, 2, 3]"); }, ""},
      {"unknown_field", [](const TempDir& d) { return d.write("u.json", "{\"totals\": {\"samples\": \"5\"}, \"bogus\": 1}"); }, "bogus"},
      {"wrong_type", [](const TempDir& d) { return d.write("w.json", "{\"totals\": {\"samples\": \"lots\"}}"); }, ""},
      {"out_of_range_negative", [](const TempDir& d) { return d.write("n.json", "{\"totals\": {\"samples\": \"5\", \"cycles\": \"-5\"}}"); }, ""},
      {"out_of_range_huge", [](const TempDir& d) { return d.write("h.json", "{\"totals\": {\"samples\": \"5\", \"cycles\": \"99999999999999999999999\"}}"); }, ""},
      {"a_trace", [](const TempDir& d) { return d.write("t.trace.json", read_all(Fixture::get().trace)); }, ""},
      {"directory", [](const TempDir& d) { return directory(d, "dir.json"); }, ""},
      {"missing", [](const TempDir& d) { return missing(d, "missing.json"); }, ""},
  };
}

class BadReport : public ::testing::TestWithParam<BadCase> {};
TEST_P(BadReport, CompareRefusesItAsBaseAndAsNew) {
  TempDir d;
  const std::string path = GetParam().make(d);
  const std::string& good = Fixture::get().report;
  {
    SCOPED_TRACE("as base");
    expect_clean_refusal({kAnalysis, "compare", path, good, "--markdown", d.file("m.md")}, path, GetParam().must_mention,
                         d.file("m.md"));
  }
  {
    SCOPED_TRACE("as new");
    expect_clean_refusal({kAnalysis, "compare", good, path}, path, GetParam().must_mention);
  }
}

// --------------------------------------------------------------------------- sweep directories

std::vector<BadCase> sweep_dir_cases() {
  return {
      {"no_manifest", [](const TempDir& d) { return directory(d, "sweep_a") + "/sweep.txt"; }, ""},
      {"empty_manifest", [](const TempDir& d) { directory(d, "sweep_b"); return d.write("sweep_b/sweep.txt", ""); }, ""},
      {"noise_manifest", [](const TempDir& d) { directory(d, "sweep_c"); return d.write("sweep_c/sweep.txt", noise(200, 8)); }, ""},
      {"manifest_is_directory", [](const TempDir& d) { return directory(d, "sweep_d/sweep.txt"); }, ""},
  };
}

class BadSweepDir : public ::testing::TestWithParam<BadCase> {};
TEST_P(BadSweepDir, CollectRefusesIt) {
  TempDir d;
  const std::string manifest = GetParam().make(d);
  expect_clean_refusal({kAnalysis, "collect", fs::path(manifest).parent_path().string()}, "sweep.txt", "");
}

auto case_name = [](const auto& info) { return info.param.name; };
INSTANTIATE_TEST_SUITE_P(Extremes, BadTrace, ::testing::ValuesIn(trace_cases()), case_name);
INSTANTIATE_TEST_SUITE_P(Extremes, BadVolume, ::testing::ValuesIn(volume_cases()), case_name);
INSTANTIATE_TEST_SUITE_P(Extremes, BadMemoryConfig, ::testing::ValuesIn(config_cases()), case_name);
INSTANTIATE_TEST_SUITE_P(Extremes, BadCameraPath, ::testing::ValuesIn(path_cases()), case_name);
INSTANTIATE_TEST_SUITE_P(Extremes, BadTransfer, ::testing::ValuesIn(transfer_cases()), case_name);
INSTANTIATE_TEST_SUITE_P(Extremes, BadReport, ::testing::ValuesIn(report_cases()), case_name);
INSTANTIATE_TEST_SUITE_P(Extremes, BadSweepDir, ::testing::ValuesIn(sweep_dir_cases()), case_name);

}  // namespace
}  // namespace extremes
