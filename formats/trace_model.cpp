// Stream hashes (FORMAT.md §Stream hashes). The hashed byte sequences are packed little-endian records
// assembled into a stack buffer and fed to XXH3 in large blocks, so the cost is one memcpy-sized write
// per row and per touch/run, never a hash call per element, and never per sample.
#include "trace_model.h"

#include <xxhash.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <string>

#include "status.h"

namespace volmem {
namespace {

// Collects packed little-endian fields and hands them to XXH3 in blocks of kBlock bytes.
class BlockHasher {
 public:
  BlockHasher() : state_(XXH3_createState()) {
    if (!state_) throw std::bad_alloc();
    XXH3_64bits_reset(state_);
  }
  ~BlockHasher() { XXH3_freeState(state_); }
  BlockHasher(const BlockHasher&) = delete;
  BlockHasher& operator=(const BlockHasher&) = delete;

  static constexpr size_t kMaxRecord = 4096;
  // Makes room for `bytes` more bytes (at most kMaxRecord) and returns where to write them.
  unsigned char* reserve(size_t bytes) {
    if (fill_ + bytes > kBlock) flush();
    unsigned char* p = buf_ + fill_;
    fill_ += bytes;
    return p;
  }
  uint64_t digest() {
    flush();
    return XXH3_64bits_digest(state_);
  }

 private:
  static constexpr size_t kBlock = 16384;
  void flush() {
    if (fill_) XXH3_64bits_update(state_, buf_, fill_);
    fill_ = 0;
  }
  XXH3_state_t* state_;
  size_t fill_ = 0;
  unsigned char buf_[kBlock];
};

// Little-endian stores: one plain store on a little-endian machine (the byte loop is what the compiler
// does not always merge, e.g. for a 32-bit value widened to the 64-bit field of a touch record).
inline unsigned char* put_u32(unsigned char* p, uint32_t v) {
  if constexpr (std::endian::native == std::endian::little) {
    std::memcpy(p, &v, 4);
  } else {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
  }
  return p + 4;
}
inline unsigned char* put_u64(unsigned char* p, uint64_t v) {
  if constexpr (std::endian::native == std::endian::little) {
    std::memcpy(p, &v, 8);
  } else {
    for (int i = 0; i < 8; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
  }
  return p + 8;
}

[[noreturn]] void bad_range(size_t row, const char* what) {
  throw Error("", "row " + std::to_string(row), std::string(what) + " range outside the frame's arrays");
}

}  // namespace

uint64_t hash_subcube_stream(const FrameTrace& t) {
  BlockHasher h;
  put_u64(h.reserve(8), t.rows.size());
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (uint64_t(r.touch_begin) + r.touch_count > t.touches.size()) bad_range(i, "touch");
    unsigned char* p = h.reserve(16);
    p = put_u32(p, r.slice);
    p = put_u32(p, r.v);
    p = put_u32(p, r.sample_count);
    put_u32(p, r.touch_count);
    const SubcubeTouch* touch = t.touches.data() + r.touch_begin;
    for (uint32_t left = r.touch_count; left;) {  // a row's touches in as few reservations as fit a block
      const uint32_t n = std::min<uint32_t>(left, BlockHasher::kMaxRecord / 12);
      unsigned char* q = h.reserve(12 * size_t(n));
      for (uint32_t k = 0; k < n; ++k) {
        q = put_u64(q, uint64_t(touch[k].id));  // 64 bits on the wire and in the hash
        q = put_u32(q, touch[k].ordinal);
      }
      touch += n;
      left -= n;
    }
  }
  return h.digest();
}

uint64_t hash_voxel_stream(const FrameTrace& t) {
  BlockHasher h;
  put_u64(h.reserve(8), t.rows.size());
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const RowRecord& r = t.rows[i];
    if (uint64_t(r.run_begin) + r.run_count > t.runs.size()) bad_range(i, "run");
    unsigned char* p = h.reserve(60);
    for (int a = 0; a < 3; ++a) p = put_u64(p, static_cast<uint64_t>(r.p0[a]));
    for (int a = 0; a < 3; ++a) p = put_u64(p, static_cast<uint64_t>(r.step[a]));
    p = put_u32(p, r.slice);
    p = put_u32(p, r.v);
    put_u32(p, r.run_count);
    const ColumnRun* run = t.runs.data() + r.run_begin;
    for (uint32_t left = r.run_count; left;) {
      const uint32_t n = std::min<uint32_t>(left, BlockHasher::kMaxRecord / 8);
      unsigned char* q = h.reserve(8 * size_t(n));
      for (uint32_t k = 0; k < n; ++k) {
        q = put_u32(q, run[k].begin);
        q = put_u32(q, run[k].length);
      }
      run += n;
      left -= n;
    }
  }
  return h.digest();
}

}  // namespace volmem
