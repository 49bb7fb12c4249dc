// `tracegen export`: a trace's access streams as reference streams for other simulators
// (docs/interop.md). Formats: DineroIV's "din" text input, DineroIV's binary input (8-byte
// little-endian records: 32-bit address, 16-bit size, 8-bit access type, 8-bit padding), and CSV
// with a header row. Levels:
//   voxel   - one reference per voxel read: 8 per sample, the 2x2x2 neighbourhood of floor(p);
//   subcube - one reference per sub-cube first touch of the sub-cube stream.
// Addresses are byte addresses of 16-bit voxels in the chosen volume layout:
//   linear  - ((z*dim_y + y)*dim_x + x) * 2
//   bricked - sub-cube-major with the trace's n: ((id * n^3) + (lz*n + ly)*n + lx) * 2 where id is
//             the sub-cube id of trace_model.h and (lx,ly,lz) the voxel's offset inside its sub-cube
//             (edge sub-cubes padded to n^3 so every sub-cube starts at id * n^3 * 2).
// Per unit (--per-unit): DESIGN §2.2's eight memory units, unit = (x&1) | (y&1)<<1 | (z&1)<<2. Each
// unit is its own memory holding its parity class, voxel (x,y,z) at local coordinates (x>>1,y>>1,z>>1)
// laid out as the layout says (linear over ceil(dim/2) per axis; bricked with (n/2)^3 voxels of each
// sub-cube per unit). The 8 references of a sample are then listed in unit order 0..7 (one per unit);
// --unit U keeps only unit U's reference (one per sample: the stream a single unit's cache sees). In
// din / dinero-binary output the unit is folded into the address above the unit-local span
// (address = unit << unit_shift | local) so the eight address spaces stay apart in one stream;
// CSV has a unit column and the plain unit-local address.
// Sub-cube level addresses are id * (bytes of one sub-cube): n^3 * 2 globally, (n/2)^3 * 2 per unit
// (all units hold a sub-cube at the same local address, DESIGN §2.4, so one reference stands for all).
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "frame_range.h"
#include "output_file.h"
#include "trace_io.h"

namespace volmem::interop {

enum class ExportFormat { kDin, kDineroBinary, kCsv };
enum class ExportLevel { kVoxel, kSubcube };
enum class VolumeLayout { kLinear, kBricked };

// Parsers for the command-line words; throw volmem::Error listing the valid words.
ExportFormat parse_export_format(const std::string& s);
ExportLevel parse_export_level(const std::string& s);
VolumeLayout parse_volume_layout(const std::string& s);

struct ExportOptions {
  ExportFormat format = ExportFormat::kDin;
  ExportLevel level = ExportLevel::kVoxel;
  VolumeLayout layout = VolumeLayout::kLinear;
  bool per_unit = false;
  int unit = -1;                    // with per_unit: only this unit (0..7); -1 = all eight
  FrameRange frames;                // a range beyond the trace is refused (resolve_frame_range)
  // Called now and then from the exporting thread with the samples exported so far (may be empty).
  std::function<void(uint64_t samples_done)> progress;
};

// Byte addresses of one layout. Every layout is separable, address(x,y,z) = ax[x] + ay[y] + az[z],
// so the hot loop does three table loads and two adds per reference.
class AddressMap {
 public:
  AddressMap(const uint32_t dims[3], uint32_t subcube_edge, VolumeLayout layout, bool per_unit);
  uint64_t voxel(uint32_t x, uint32_t y, uint32_t z) const { return ax_[x] + ay_[y] + az_[z]; }
  uint64_t subcube(uint64_t id) const { return id * subcube_bytes_; }
  uint64_t subcube_bytes() const { return subcube_bytes_; }
  unsigned unit_shift() const { return unit_shift_; }     // per unit: bits of the unit-local span
  uint64_t max_voxel_address() const { return max_voxel_; }  // largest address + 1 of one memory
  uint64_t subcube_count() const { return subcube_count_; }

 private:
  std::vector<uint64_t> ax_, ay_, az_;
  uint64_t subcube_bytes_ = 0, max_voxel_ = 0, subcube_count_ = 0;
  unsigned unit_shift_ = 0;
};

// Buffered output by the output-path rules of output_file.h: a regular file (or a symlink's target)
// written to "<path>.tmp.<pid>" and renamed by commit(); a device, FIFO or socket directly; "-" stdout.
// Destroying an uncommitted file sink removes the temporary file, so a failed export never leaves a
// file that looks complete.
class OutputSink {
 public:
  explicit OutputSink(const std::string& path);
  ~OutputSink();
  OutputSink(const OutputSink&) = delete;
  OutputSink& operator=(const OutputSink&) = delete;

  // Room for up to `bytes` (<= kReserveMax) at the write position; advance() by what was used.
  char* reserve(size_t bytes) {
    if (fill_ + bytes > buf_.size()) flush();
    return buf_.data() + fill_;
  }
  void advance(size_t bytes) { fill_ += bytes; written_ += bytes; }
  void write(const char* data, size_t bytes);
  void commit();  // flushes; for a file: fsync, close, rename
  uint64_t bytes_written() const { return written_; }
  static constexpr size_t kReserveMax = 4096;

 private:
  void flush();
  std::unique_ptr<volmem::OutputFile> file_;
  std::vector<char> buf_;
  size_t fill_ = 0;
  uint64_t written_ = 0;
};

struct ExportStats {
  uint32_t frames = 0;
  uint64_t samples = 0;
  uint64_t references = 0;
  uint64_t bytes = 0;
  double seconds = 0;
};

// Writes the selected frames' references to out (does not commit it). Throws volmem::Error on a bad
// trace or an option the trace cannot satisfy (an address that does not fit 32 bits in dinero-binary,
// a sub-cube larger than the 16-bit size field, a missing stream).
ExportStats export_trace(const TraceReader& reader, const ExportOptions& options, OutputSink& out);

// The CSV header line of a level (without newline), for documentation and readers.
const char* csv_header(ExportLevel level);

}  // namespace volmem::interop
