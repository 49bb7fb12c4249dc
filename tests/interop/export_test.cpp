// `tracegen export` library (tracegen/export.h) against the trace's own decode: record counts, first
// and last records, the whole reference stream recomputed independently, the recorded stream hashes
// rebuilt from the CSV, the layouts' address arithmetic, and the refusals.
#include <gtest/gtest.h>
#include <unistd.h>
#include <xxhash.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "export.h"
#include "status.h"
#include "trace_builder.h"
#include "trace_io.h"

namespace volmem::interop {
namespace {

const uint32_t kDims[3] = {40, 36, 32};
constexpr uint32_t kN = 4;

std::string temp_path(const std::string& name) {
  return testing::TempDir() + "/" + name + "." + std::to_string(::getpid());
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A two-frame trace with DDA rows, holes and single-sample rows, written through the public writer.
std::string make_trace(const uint32_t dims[3] = kDims) {
  const std::string path = temp_path("export-src.trace");
  pb::TraceHeader h;
  h.mutable_volume()->set_dim_x(dims[0]);
  h.mutable_volume()->set_dim_y(dims[1]);
  h.mutable_volume()->set_dim_z(dims[2]);
  h.mutable_renderer()->set_subcube_edge(kN);
  h.set_frame_count(2);
  h.add_levels("subcube");
  h.add_levels("voxel");
  TraceWriter w(path, h);
  for (uint32_t f = 0; f < 2; ++f) {
    FrameBuilder b(f, dims, kN);
    for (uint32_t slice = 0; slice < 3; ++slice)
      for (uint32_t v = 0; v < 5; ++v) {
        const int64_t p0[3] = {kFixedOne + 7001 * v + 100 * f, kFixedOne * 2 + 50000 * v, kFixedOne * (3 + 5 * slice) + 11 * v};
        const int64_t step[3] = {70001, 3000, 977};
        for (int64_t c = 0; c < 25; ++c) {
          if (v == 1 && c % 7 == 3) continue;   // holes
          if (v == 3 && c != 9) continue;       // one sample
          b.add_sample(slice, v, c, p0[0] + c * step[0], p0[1] + c * step[1], p0[2] + c * step[2]);
        }
      }
    w.add_frame(b.finish(), nullptr);
  }
  w.finish();
  return path;
}

std::string export_to_string(const TraceReader& r, const ExportOptions& o, ExportStats* stats = nullptr) {
  const std::string path = temp_path("export-out");
  {
    OutputSink out(path);
    const ExportStats s = export_trace(r, o, out);
    out.commit();
    if (stats) *stats = s;
  }
  std::string bytes = slurp(path);
  std::remove(path.c_str());
  return bytes;
}

uint64_t linear_address(uint32_t x, uint32_t y, uint32_t z) {
  return ((uint64_t(z) * kDims[1] + y) * kDims[0] + x) * 2;
}

// The voxel reference stream computed straight from the decoded frame: 8 per sample, x fastest.
std::vector<uint64_t> expected_linear_refs(const FrameTrace& t) {
  std::vector<uint64_t> out;
  for (const RowRecord& r : t.rows)
    for_each_sample(t, r, [&](uint32_t, int64_t x, int64_t y, int64_t z) {
      const uint32_t bx = uint32_t(x >> kFracBits), by = uint32_t(y >> kFracBits), bz = uint32_t(z >> kFracBits);
      for (uint32_t dz = 0; dz < 2; ++dz)
        for (uint32_t dy = 0; dy < 2; ++dy)
          for (uint32_t dx = 0; dx < 2; ++dx) out.push_back(linear_address(bx + dx, by + dy, bz + dz));
    });
  return out;
}

std::vector<uint64_t> parse_binary(const std::string& bytes, std::vector<uint16_t>* sizes = nullptr) {
  std::vector<uint64_t> out;
  for (size_t i = 0; i + 8 <= bytes.size(); i += 8) {
    const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + i);
    out.push_back(uint64_t(p[0]) | uint64_t(p[1]) << 8 | uint64_t(p[2]) << 16 | uint64_t(p[3]) << 24);
    if (sizes) sizes->push_back(uint16_t(p[4] | p[5] << 8));
    EXPECT_EQ(p[6], 0) << "access type must be 0 (read)";
    EXPECT_EQ(p[7], 0) << "padding";
  }
  return out;
}

std::vector<uint64_t> parse_din(const std::string& text) {
  std::vector<uint64_t> out;
  std::istringstream in(text);
  std::string label, hex;
  while (in >> label >> hex) {
    EXPECT_EQ(label, "0");
    out.push_back(std::stoull(hex, nullptr, 16));
  }
  return out;
}

std::vector<std::vector<int64_t>> parse_csv(const std::string& text, std::string* header) {
  std::istringstream in(text);
  std::getline(in, *header);
  std::vector<std::vector<int64_t>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<int64_t> f;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) f.push_back(std::stoll(cell));
    rows.push_back(f);
  }
  return rows;
}

uint64_t hash_of(const std::vector<uint64_t>& v) { return XXH3_64bits(v.data(), v.size() * sizeof(uint64_t)); }

class Export : public testing::Test {
 protected:
  static void SetUpTestSuite() { path_ = new std::string(make_trace()); }
  static void TearDownTestSuite() {
    std::remove(path_->c_str());
    delete path_;
  }
  static std::string* path_;
};
std::string* Export::path_ = nullptr;

TEST_F(Export, DineroBinaryIsEightBytesPerReferenceAndEqualsTheDecode) {
  TraceReader r(*path_);
  ExportOptions o;
  o.format = ExportFormat::kDineroBinary;
  o.frames = {0, 1};
  ExportStats s;
  const std::string bytes = export_to_string(r, o, &s);
  const FrameTrace t = r.read_frame(0, StreamSelection{});
  ASSERT_EQ(bytes.size(), 8 * 8 * t.sample_count());
  EXPECT_EQ(s.references, 8 * t.sample_count());
  EXPECT_EQ(s.frames, 1u);
  std::vector<uint16_t> sizes;
  const std::vector<uint64_t> got = parse_binary(bytes, &sizes);
  const std::vector<uint64_t> want = expected_linear_refs(t);
  ASSERT_EQ(got.size(), want.size());
  EXPECT_EQ(got.front(), want.front());
  EXPECT_EQ(got.back(), want.back());
  EXPECT_EQ(hash_of(got), hash_of(want)) << "the whole access stream";
  for (uint16_t size : sizes) ASSERT_EQ(size, 2) << "16-bit voxels";
}

TEST_F(Export, DinTextCarriesTheSameAddressesAsBinary) {
  TraceReader r(*path_);
  ExportOptions o;
  o.format = ExportFormat::kDineroBinary;
  const std::vector<uint64_t> bin = parse_binary(export_to_string(r, o));
  o.format = ExportFormat::kDin;
  const std::string din = export_to_string(r, o);
  EXPECT_EQ(din.substr(0, 2), "0 ");
  EXPECT_EQ(parse_din(din), bin);
  uint64_t samples = r.read_frame_info(0).sample_count() + r.read_frame_info(1).sample_count();
  EXPECT_EQ(bin.size(), 8 * samples) << "all frames by default";
}

TEST_F(Export, BrickedAddressesLieInTheVoxelsSubcube) {
  TraceReader r(*path_);
  ExportOptions o;
  o.format = ExportFormat::kCsv;
  o.layout = VolumeLayout::kBricked;
  std::string header;
  const auto rows = parse_csv(export_to_string(r, o), &header);
  ASSERT_EQ(header, csv_header(ExportLevel::kVoxel));
  const uint64_t gx = (kDims[0] + kN - 1) / kN, gy = (kDims[1] + kN - 1) / kN;
  const uint64_t bytes_per_subcube = uint64_t(kN) * kN * kN * 2;
  for (const auto& f : rows) {
    ASSERT_EQ(f.size(), 14u);
    const int64_t vx = f[10], vy = f[11], vz = f[12], addr = f[13];
    const uint64_t id = uint64_t(vx / kN) + gx * (uint64_t(vy / kN) + gy * uint64_t(vz / kN));
    ASSERT_EQ(uint64_t(addr) / bytes_per_subcube, id);
    ASSERT_EQ(uint64_t(addr) % bytes_per_subcube / 2, uint64_t((vz % kN) * kN * kN + (vy % kN) * kN + vx % kN));
    // the referenced voxel is the neighbour of the sample's base named in the row
    const int64_t k = f[8];
    ASSERT_EQ(vx, (f[5] >> kFracBits) + (k & 1));
    ASSERT_EQ(vz, (f[7] >> kFracBits) + ((k >> 2) & 1));
    ASSERT_EQ(f[9], (vx & 1) | (vy & 1) << 1 | (vz & 1) << 2) << "unit = voxel parity";
  }
}

TEST(AddressMap, EveryLayoutIsInjectiveAndInsideItsSpan) {
  for (VolumeLayout layout : {VolumeLayout::kLinear, VolumeLayout::kBricked})
    for (bool per_unit : {false, true}) {
      const AddressMap map(kDims, kN, layout, per_unit);
      std::set<uint64_t> seen[8];
      for (uint32_t z = 0; z < kDims[2]; ++z)
        for (uint32_t y = 0; y < kDims[1]; ++y)
          for (uint32_t x = 0; x < kDims[0]; ++x) {
            const unsigned unit = per_unit ? (x & 1) | (y & 1) << 1 | (z & 1) << 2 : 0;
            const uint64_t a = map.voxel(x, y, z);
            ASSERT_LT(a, map.max_voxel_address());
            ASSERT_EQ(a % 2, 0u);
            ASSERT_TRUE(seen[unit].insert(a).second) << "two voxels share address " << a;
          }
      if (per_unit) {
        EXPECT_EQ(map.subcube_bytes(), (kN / 2) * (kN / 2) * (kN / 2) * 2u);
        EXPECT_LE(map.max_voxel_address(), uint64_t{1} << map.unit_shift());
      }
    }
}

TEST_F(Export, PerUnitListsOneReferencePerUnitInUnitOrder) {
  TraceReader r(*path_);
  const FrameTrace t = r.read_frame(0, StreamSelection{});
  const AddressMap map(kDims, kN, VolumeLayout::kLinear, true);
  ExportOptions o;
  o.format = ExportFormat::kDin;
  o.per_unit = true;
  o.frames.end = 1;
  const std::vector<uint64_t> all = parse_din(export_to_string(r, o));
  ASSERT_EQ(all.size(), 8 * t.sample_count());
  for (size_t i = 0; i < all.size(); ++i) ASSERT_EQ(all[i] >> map.unit_shift(), i % 8) << "unit tag above the unit span";
  o.unit = 5;
  const std::vector<uint64_t> one = parse_din(export_to_string(r, o));
  ASSERT_EQ(one.size(), t.sample_count()) << "--unit U: one reference per sample";
  for (size_t i = 0; i < one.size(); ++i) ASSERT_EQ(one[i], all[8 * i + 5] - (uint64_t{5} << map.unit_shift()));
}

// Item 4 of the issue: the sub-cube export rebuilds exactly the stream whose hash tracegen recorded.
TEST_F(Export, SubcubeCsvRebuildsTheRecordedStreamHash) {
  TraceReader r(*path_);
  ExportOptions o;
  o.format = ExportFormat::kCsv;
  o.level = ExportLevel::kSubcube;
  std::string header;
  const auto lines = parse_csv(export_to_string(r, o), &header);
  ASSERT_EQ(header, csv_header(ExportLevel::kSubcube));
  for (uint32_t f = 0; f < 2; ++f) {
    const FrameTrace orig = r.read_frame(f, StreamSelection{true, false});
    FrameTrace rebuilt;
    size_t count = 0;
    for (const auto& l : lines) {
      if (l[0] != f) continue;
      ++count;
      const uint32_t slice = uint32_t(l[1]), v = uint32_t(l[2]);
      if (rebuilt.rows.empty() || rebuilt.rows.back().slice != slice || rebuilt.rows.back().v != v) {
        RowRecord row;
        row.slice = slice;
        row.v = v;
        row.sample_count = uint32_t(l[3]);
        row.touch_begin = uint32_t(rebuilt.touches.size());
        rebuilt.rows.push_back(row);
      }
      rebuilt.rows.back().touch_count++;
      rebuilt.touches.push_back(SubcubeTouch{uint32_t(l[6]), uint32_t(l[4])});
      ASSERT_EQ(l[10], l[6] * int64_t(kN * kN * kN * 2)) << "address = id * bytes per sub-cube";
    }
    EXPECT_EQ(count, orig.info.subcube_touch_count());
    EXPECT_EQ(rebuilt.touches.front().id, orig.touches.front().id);
    EXPECT_EQ(rebuilt.touches.back().id, orig.touches.back().id);
    EXPECT_EQ(hash_subcube_stream(rebuilt), orig.info.subcube_hash()) << "frame " << f;
  }
}

TEST_F(Export, VoxelCsvRebuildsTheTraceThroughTheWriterApi) {
  TraceReader r(*path_);
  ExportOptions o;
  o.format = ExportFormat::kCsv;
  std::string header;
  const auto lines = parse_csv(export_to_string(r, o), &header);
  FrameBuilder b(0, kDims, kN);
  int64_t last = -1;
  for (const auto& l : lines) {
    if (l[0] != 0) break;
    if (l[4] == last) continue;  // 8 lines per sample
    last = l[4];
    b.add_sample(uint32_t(l[1]), uint32_t(l[2]), l[3], l[5], l[6], l[7]);
  }
  const FrameTrace rebuilt = b.finish();
  const pb::FrameInfo orig = r.read_frame_info(0);
  EXPECT_EQ(rebuilt.info.sample_count(), orig.sample_count());
  EXPECT_EQ(rebuilt.info.voxel_hash(), orig.voxel_hash());
  EXPECT_EQ(rebuilt.info.subcube_hash(), orig.subcube_hash());
}

TEST_F(Export, RefusesWhatTheTraceCannotGive) {
  TraceReader r(*path_);
  ExportOptions o;
  o.frames.first = 5;
  EXPECT_THROW(export_to_string(r, o), Error);
  o.frames = {0, r.frame_count() + 1};  // not clipped to the trace
  EXPECT_THROW(export_to_string(r, o), Error);
  o = ExportOptions{};
  o.unit = 2;  // without --per-unit
  EXPECT_THROW(export_to_string(r, o), Error);
  const FrameRange range = parse_frame_range("2:5");
  EXPECT_EQ(range.first, 2u);
  EXPECT_EQ(range.end, 5u);
  EXPECT_THROW(parse_export_format("dinero"), Error);
}

TEST(ExportLimits, DineroBinaryRefusesAddressesBeyond32Bits) {
  const uint32_t big[3] = {2048, 2048, 1024};  // 8 GiB of 16-bit voxels
  const std::string path = make_trace(big);
  TraceReader r(path);
  ExportOptions o;
  o.format = ExportFormat::kDineroBinary;
  try {
    export_to_string(r, o);
    FAIL() << "accepted 33-bit addresses";
  } catch (const Error& e) {
    EXPECT_NE(e.problem().find("32-bit"), std::string::npos) << e.what();
  }
  o.format = ExportFormat::kDin;  // text has no width limit
  EXPECT_GT(export_to_string(r, o).size(), 0u);
  std::remove(path.c_str());
}

TEST(OutputSink, AnUncommittedFileLeavesNothingBehind) {
  const std::string path = temp_path("sink-out");
  {
    OutputSink out(path);
    out.write("partial", 7);
  }
  EXPECT_NE(::access(path.c_str(), F_OK), 0) << "no file under the final name";
  EXPECT_NE(::access((path + ".tmp." + std::to_string(::getpid())).c_str(), F_OK), 0) << "temporary removed";
}

}  // namespace
}  // namespace volmem::interop
