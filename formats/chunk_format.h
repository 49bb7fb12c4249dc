// Private to the formats library. FORMAT.md §3 (file header), §4 (chunk header), §6 (footer) and the
// chunk naming of §11: the byte layout that the writer produces and the reader and recovery scan
// check, in one place so the two sides cannot drift apart (as LevelDB's db/log_format.h serves
// log_writer and log_reader). The public constants (sizes, kinds, versions) stay in trace_io.h.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>

#include "huge_pages.h"
#include "trace_io.h"

namespace volmem::trace_detail {

// All integers little-endian (FORMAT.md §1).
inline constexpr unsigned char kFileMagic[8] = {0x89, 'V', 'M', 'T', '\r', '\n', 0x1a, '\n'};
inline constexpr unsigned char kChunkMagic[4] = {'V', 'M', 'C', 'K'};
inline constexpr unsigned char kFooterMagic[8] = {0x89, 'V', 'M', 'T', 'E', 'N', 'D', '\n'};
inline constexpr uint8_t kCodecZstd = 1;
inline constexpr uint32_t kIncompatibleFlagsMask = 0xffff0000u;  // unknown bits here: refuse the file
// Protobuf refuses messages of 2 GiB and more, so no chunk payload can be larger.
inline constexpr uint64_t kMaxRawBytes = (uint64_t{1} << 31) - 1;
inline constexpr int kZstdLevel = 3;

inline void put_le(unsigned char* p, uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}
inline uint64_t get_le(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= uint64_t(p[i]) << (8 * i);
  return v;
}

struct ChunkHeader {
  uint8_t kind = 0;
  uint8_t codec = 0;
  uint16_t reserved = 0;
  uint32_t ordinal = 0;
  uint32_t frame = kNoFrame;
  uint64_t stored = 0;
  uint64_t raw = 0;
  uint64_t payload_hash = 0;
};

// Fills the 48 bytes at out (the header hash included).
void encode_chunk_header(const ChunkHeader& h, unsigned char* out);
// Why a chunk header is not acceptable (nullptr: it is).
const char* decode_chunk_header(const unsigned char* in, ChunkHeader* h);

// "chunk <k> (frame <f>)", with "-" for an unknown ordinal or no frame (FORMAT.md §11).
std::string chunk_place(std::optional<uint32_t> ordinal, uint32_t frame);
std::string hex64(uint64_t v);

// A growable byte buffer that keeps its memory and never zero-fills: chunks are read, decompressed
// and compressed into buffers reused from frame to frame, so a long replay does not pay page faults
// and memsets for every frame's tens of megabytes.
// Large ones on huge pages where the kernel has them (huge_pages.h).
struct Buffer {
  struct Free {
    void operator()(char* p) const noexcept { std::free(p); }
  };
  std::unique_ptr<char[], Free> bytes;
  size_t capacity = 0;
  char* get(size_t n) {
    if (n > capacity) {
      bytes.reset(static_cast<char*>(allocate_huge_if_large(n)));
      capacity = n;
    }
    return bytes.get();
  }
};
struct Bytes {
  const char* data = nullptr;
  size_t size = 0;
};

}  // namespace volmem::trace_detail
