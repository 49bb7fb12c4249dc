// `tracegen export` library (export.h). The frame loops are templates over the record emitter so the
// per-reference path has no virtual call and no allocation: decode a frame once, then walk its rows,
// three table loads per address, and format straight into the output buffer.
#include "export.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <future>

#include "status.h"

namespace volmem::interop {
namespace {

const char* const kVoxelCsvHeader = "frame,slice,row,column,sample,x,y,z,neighbour,unit,vx,vy,vz,address";
const char* const kSubcubeCsvHeader = "frame,slice,row,row_samples,ordinal,sample,subcube,sx,sy,sz,address";

uint64_t ceil_div(uint64_t a, uint64_t b) { return (a + b - 1) / b; }

inline char* put_dec(char* p, uint64_t v) { return std::to_chars(p, p + 24, v).ptr; }
inline char* put_dec(char* p, int64_t v) { return std::to_chars(p, p + 24, v).ptr; }

inline char* put_hex(char* p, uint64_t v) {
  static const char digits[] = "0123456789abcdef";
  char tmp[16];
  int n = 0;
  do {
    tmp[n++] = digits[v & 15];
    v >>= 4;
  } while (v);
  while (n) *p++ = tmp[--n];
  return p;
}

inline void put_le(char* p, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<char>(v >> (8 * i));
}

// One voxel reference with its context (the CSV emitter uses all of it, the others only the address).
struct VoxelRef {
  uint32_t frame, slice, v, column;
  uint64_t sample;
  int64_t x, y, z;
  unsigned neighbour, unit;
  uint32_t vx, vy, vz;
  uint64_t address;
};

struct SubcubeRef {
  uint32_t frame, slice, v, row_samples, ordinal;
  uint64_t sample, id, sx, sy, sz, address;
};

class DinEmitter {
 public:
  explicit DinEmitter(OutputSink& out) : out_(out) {}
  void sample(const VoxelRef&) {}
  void voxel(const VoxelRef& r) { line(r.address); }
  void subcube(const SubcubeRef& r) { line(r.address); }

 private:
  // DineroIV "din": "<label> <hex address>", label 0 = data read.
  void line(uint64_t address) {
    char* p = out_.reserve(24);
    char* q = p;
    *q++ = '0';
    *q++ = ' ';
    q = put_hex(q, address);
    *q++ = '\n';
    out_.advance(size_t(q - p));
  }
  OutputSink& out_;
};

class BinaryEmitter {
 public:
  BinaryEmitter(OutputSink& out, uint16_t voxel_size, uint16_t subcube_size)
      : out_(out), voxel_size_(voxel_size), subcube_size_(subcube_size) {}
  void sample(const VoxelRef&) {}
  void voxel(const VoxelRef& r) { record(r.address, voxel_size_); }
  void subcube(const SubcubeRef& r) { record(r.address, subcube_size_); }

 private:
  // DineroIV binary input: 4-byte LE address, 2-byte LE size, 1-byte access type (0 = read), 1 pad.
  void record(uint64_t address, uint16_t size) {
    char* p = out_.reserve(8);
    put_le(p, address, 4);
    put_le(p + 4, size, 2);
    p[6] = 0;
    p[7] = 0;
    out_.advance(8);
  }
  OutputSink& out_;
  uint16_t voxel_size_, subcube_size_;
};

class CsvEmitter {
 public:
  explicit CsvEmitter(OutputSink& out) : out_(out) {}
  // The first eight fields are the sample's; they are formatted once and copied into its 8 lines.
  void sample(const VoxelRef& r) {
    char* q = prefix_;
    q = field(q, uint64_t(r.frame));
    q = field(q, uint64_t(r.slice));
    q = field(q, uint64_t(r.v));
    q = field(q, uint64_t(r.column));
    q = field(q, r.sample);
    q = field(q, r.x);
    q = field(q, r.y);
    q = field(q, r.z);
    prefix_len_ = size_t(q - prefix_);
  }
  void voxel(const VoxelRef& r) {
    char* p = out_.reserve(256);
    std::memcpy(p, prefix_, prefix_len_);
    char* q = p + prefix_len_;
    *q++ = char('0' + r.neighbour);
    *q++ = ',';
    *q++ = char('0' + r.unit);
    *q++ = ',';
    q = field(q, uint64_t(r.vx));
    q = field(q, uint64_t(r.vy));
    q = field(q, uint64_t(r.vz));
    q = put_dec(q, r.address);
    *q++ = '\n';
    out_.advance(size_t(q - p));
  }
  void subcube(const SubcubeRef& r) {
    char* p = out_.reserve(256);
    char* q = p;
    q = field(q, uint64_t(r.frame));
    q = field(q, uint64_t(r.slice));
    q = field(q, uint64_t(r.v));
    q = field(q, uint64_t(r.row_samples));
    q = field(q, uint64_t(r.ordinal));
    q = field(q, r.sample);
    q = field(q, r.id);
    q = field(q, r.sx);
    q = field(q, r.sy);
    q = field(q, r.sz);
    q = put_dec(q, r.address);
    *q++ = '\n';
    out_.advance(size_t(q - p));
  }

 private:
  template <class T>
  static char* field(char* q, T v) {
    q = put_dec(q, v);
    *q++ = ',';
    return q;
  }
  OutputSink& out_;
  char prefix_[8 * 24];
  size_t prefix_len_ = 0;
};

// The 8 neighbourhood offsets in neighbourhood order k = dx | dy<<1 | dz<<2.
constexpr uint32_t off(unsigned k, int axis) { return (k >> axis) & 1u; }

template <class E>
uint64_t emit_voxels(const FrameTrace& t, const AddressMap& map, const ExportOptions& o, uint64_t unit_stride,
                     uint64_t samples_before, E& e) {
  uint64_t refs = 0;
  VoxelRef r{};
  r.frame = t.info.frame();
  const bool per_unit = o.per_unit;
  size_t rows_done = 0;
  for (const RowRecord& row : t.rows) {
    if (o.progress && ++rows_done % 4096 == 0) o.progress(samples_before + row.sample_begin);
    r.slice = row.slice;
    r.v = row.v;
    uint64_t sample = row.sample_begin;
    for_each_sample(t, row, [&](uint32_t column, int64_t x, int64_t y, int64_t z) {
      r.column = column;
      r.sample = sample++;
      r.x = x;
      r.y = y;
      r.z = z;
      const uint32_t bx = uint32_t(x >> kFracBits), by = uint32_t(y >> kFracBits), bz = uint32_t(z >> kFracBits);
      const unsigned parity = (bx & 1u) | (by & 1u) << 1 | (bz & 1u) << 2;
      e.sample(r);
      for (unsigned i = 0; i < 8; ++i) {
        // neighbourhood order, or unit order (unit u is the neighbour k = u ^ parity of the base)
        const unsigned k = per_unit ? (i ^ parity) : i;
        const unsigned unit = k ^ parity;
        if (o.unit >= 0 && int(unit) != o.unit) continue;
        r.neighbour = k;
        r.unit = unit;
        r.vx = bx + off(k, 0);
        r.vy = by + off(k, 1);
        r.vz = bz + off(k, 2);
        r.address = map.voxel(r.vx, r.vy, r.vz) + unit * unit_stride;
        e.voxel(r);
        ++refs;
      }
    });
  }
  return refs;
}

template <class E>
uint64_t emit_subcubes(const FrameTrace& t, const AddressMap& map, const uint64_t grid[3], E& e) {
  SubcubeRef r{};
  r.frame = t.info.frame();
  for (const RowRecord& row : t.rows) {
    r.slice = row.slice;
    r.v = row.v;
    r.row_samples = row.sample_count;
    for (uint32_t i = 0; i < row.touch_count; ++i) {
      const SubcubeTouch& touch = t.touches[row.touch_begin + i];
      r.ordinal = touch.ordinal;
      r.sample = row.sample_begin + touch.ordinal;
      r.id = touch.id;
      r.sx = touch.id % grid[0];
      r.sy = (touch.id / grid[0]) % grid[1];
      r.sz = touch.id / (grid[0] * grid[1]);
      r.address = map.subcube(touch.id);
      e.subcube(r);
    }
  }
  return t.touches.size();
}

template <class E>
ExportStats export_frames(const TraceReader& reader, const ExportOptions& o, const FrameRange& frames,
                          const AddressMap& map, const uint64_t grid[3], uint64_t unit_stride, E& e) {
  ExportStats s;
  const uint32_t end = frames.end;
  StreamSelection sel;
  uint64_t samples_done = 0;
  sel.subcubes = o.level == ExportLevel::kSubcube;
  sel.voxels = o.level == ExportLevel::kVoxel;
  // Decode frame f+1 on a second thread while frame f is formatted and written (read_frame is
  // thread-safe), so the export runs at the speed of the slower of the two, not their sum.
  auto decode = [&reader, sel](uint32_t f) { return reader.read_frame(f, sel); };
  std::future<FrameTrace> next;
  if (frames.first < end) next = std::async(std::launch::async, decode, frames.first);
  for (uint32_t f = frames.first; f < end; ++f) {
    FrameTrace t = next.get();
    if (f + 1 < end) next = std::async(std::launch::async, decode, f + 1);
    if (sel.voxels && !t.has_voxels)
      throw Error(reader.path(), "frame " + std::to_string(f), "the trace has no voxel stream (record with --levels voxel)");
    if (sel.subcubes && !t.has_subcubes)
      throw Error(reader.path(), "frame " + std::to_string(f), "the trace has no sub-cube stream (record with --levels subcube)");
    s.references += sel.voxels ? emit_voxels(t, map, o, unit_stride, samples_done, e) : emit_subcubes(t, map, grid, e);
    samples_done += t.sample_count();
    if (o.progress) o.progress(samples_done);
    s.samples += t.sample_count();
    ++s.frames;
  }
  return s;
}

}  // namespace

ExportFormat parse_export_format(const std::string& s) {
  if (s == "din") return ExportFormat::kDin;
  if (s == "dinero-binary") return ExportFormat::kDineroBinary;
  if (s == "csv") return ExportFormat::kCsv;
  throw Error("", "--format", "unknown format '" + s + "' (valid: din, dinero-binary, csv)");
}

ExportLevel parse_export_level(const std::string& s) {
  if (s == "voxel") return ExportLevel::kVoxel;
  if (s == "subcube") return ExportLevel::kSubcube;
  throw Error("", "--level", "unknown level '" + s + "' (valid: voxel, subcube)");
}

VolumeLayout parse_volume_layout(const std::string& s) {
  if (s == "linear") return VolumeLayout::kLinear;
  if (s == "bricked") return VolumeLayout::kBricked;
  throw Error("", "--layout", "unknown layout '" + s + "' (valid: linear, bricked)");
}

const char* csv_header(ExportLevel level) {
  return level == ExportLevel::kVoxel ? kVoxelCsvHeader : kSubcubeCsvHeader;
}

AddressMap::AddressMap(const uint32_t dims[3], uint32_t n, VolumeLayout layout, bool per_unit) {
  if (n < 2 || n % 2) throw Error("", "sub-cube edge", "n = " + std::to_string(n) + " must be even and >= 2");
  const uint64_t g[3] = {ceil_div(dims[0], n), ceil_div(dims[1], n), ceil_div(dims[2], n)};
  subcube_count_ = g[0] * g[1] * g[2];
  // per unit, each axis shrinks by 2 (coordinate c -> c>>1) and a sub-cube holds (n/2)^3 voxels
  const uint64_t e = per_unit ? n / 2 : n;           // sub-cube edge inside one memory
  const uint64_t cells = e * e * e;                  // voxels of one sub-cube in one memory
  std::vector<uint64_t>* t[3] = {&ax_, &ay_, &az_};
  const uint64_t h[3] = {per_unit ? ceil_div(dims[0], 2) : dims[0], per_unit ? ceil_div(dims[1], 2) : dims[1],
                         per_unit ? ceil_div(dims[2], 2) : dims[2]};
  const unsigned sh = per_unit ? 1 : 0;
  for (int a = 0; a < 3; ++a) {
    t[a]->resize(dims[a]);
    for (uint64_t c = 0; c < dims[a]; ++c) {
      uint64_t v;
      if (layout == VolumeLayout::kLinear) {
        const uint64_t stride = a == 0 ? 1 : a == 1 ? h[0] : h[0] * h[1];
        v = (c >> sh) * stride;
      } else {
        const uint64_t brick_stride = a == 0 ? 1 : a == 1 ? g[0] : g[0] * g[1];
        const uint64_t local_stride = a == 0 ? 1 : a == 1 ? e : e * e;
        v = (c / n) * brick_stride * cells + ((c % n) >> sh) * local_stride;
      }
      (*t[a])[c] = 2 * v;  // 16-bit voxels
    }
  }
  subcube_bytes_ = 2 * cells;
  max_voxel_ = layout == VolumeLayout::kLinear ? 2 * h[0] * h[1] * h[2] : subcube_bytes_ * subcube_count_;
  unit_shift_ = 1;
  while ((uint64_t{1} << unit_shift_) < max_voxel_) ++unit_shift_;
}

OutputSink::OutputSink(const std::string& path)
    : file_(std::make_unique<volmem::OutputFile>(path, /*durable=*/true)), buf_(size_t{1} << 20) {}

OutputSink::~OutputSink() = default;  // the OutputFile removes an uncommitted temporary

void OutputSink::write(const char* data, size_t bytes) {
  while (bytes) {
    const size_t n = std::min(bytes, kReserveMax);
    std::memcpy(reserve(n), data, n);
    advance(n);
    data += n;
    bytes -= n;
  }
}

void OutputSink::flush() {
  if (fill_) file_->write(buf_.data(), fill_);
  fill_ = 0;
}

void OutputSink::commit() {
  flush();
  file_->commit();
}

ExportStats export_trace(const TraceReader& reader, const ExportOptions& o, OutputSink& out) {
  const auto t0 = std::chrono::steady_clock::now();
  const pb::TraceHeader& h = reader.header();
  const uint32_t dims[3] = {h.volume().dim_x(), h.volume().dim_y(), h.volume().dim_z()};
  const uint32_t n = h.renderer().subcube_edge();
  if (o.unit >= 0 && (!o.per_unit || o.unit > 7))
    throw Error("", "--unit", "needs --per-unit and a unit 0..7");
  if (o.unit >= 0 && o.level != ExportLevel::kVoxel)
    throw Error("", "--unit", "applies to the voxel level only (all units share sub-cube addresses)");
  const FrameRange frames = resolve_frame_range(o.frames, reader.frame_count(), reader.path());
  const AddressMap map(dims, n, o.layout, o.per_unit);
  const uint64_t grid[3] = {ceil_div(dims[0], n), ceil_div(dims[1], n), ceil_div(dims[2], n)};
  // the unit goes above the unit-local span in din/binary (all eight units in one stream only)
  const bool tag_units = o.per_unit && o.unit < 0 && o.format != ExportFormat::kCsv && o.level == ExportLevel::kVoxel;
  const uint64_t unit_stride = tag_units ? uint64_t{1} << map.unit_shift() : 0;
  ExportStats s;
  switch (o.format) {
    case ExportFormat::kDin: {
      DinEmitter e(out);
      s = export_frames(reader, o, frames, map, grid, unit_stride, e);
      break;
    }
    case ExportFormat::kDineroBinary: {
      const uint64_t top = o.level == ExportLevel::kVoxel
                               ? (tag_units ? 8 * unit_stride : map.max_voxel_address())
                               : map.subcube_bytes() * map.subcube_count();
      if (top > (uint64_t{1} << 32))
        throw Error(reader.path(), "--format dinero-binary",
                    "addresses up to " + std::to_string(top - 1) +
                        " do not fit the 32-bit address field; use --format din or csv, or --per-unit --unit U");
      if (map.subcube_bytes() > 0xffff && o.level == ExportLevel::kSubcube)
        throw Error(reader.path(), "--format dinero-binary",
                    "a sub-cube of " + std::to_string(map.subcube_bytes()) +
                        " bytes does not fit the 16-bit size field; use --per-unit or --format din");
      BinaryEmitter e(out, 2, static_cast<uint16_t>(std::min<uint64_t>(map.subcube_bytes(), 0xffff)));
      s = export_frames(reader, o, frames, map, grid, unit_stride, e);
      break;
    }
    case ExportFormat::kCsv: {
      out.write(csv_header(o.level), std::strlen(csv_header(o.level)));
      out.write("\n", 1);
      CsvEmitter e(out);
      s = export_frames(reader, o, frames, map, grid, 0, e);
      break;
    }
  }
  s.bytes = out.bytes_written();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace volmem::interop
