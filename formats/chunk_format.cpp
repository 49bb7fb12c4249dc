// FORMAT.md §4 (chunk header encode and decode), the chunk kind names of §4 and the
// "chunk <k> (frame <f>)" places of §11. One implementation for the writer, the reader and the
// recovery scan, so a chunk header is written and checked by the same code.
#include "chunk_format.h"

#include <xxhash.h>

#include <cstdio>
#include <cstring>

namespace volmem {

const char* chunk_kind_name(ChunkKind k) {
  switch (k) {
    case ChunkKind::kHeader: return "header";
    case ChunkKind::kFrameInfo: return "frame_info";
    case ChunkKind::kSubcube: return "subcube";
    case ChunkKind::kVoxel: return "voxel";
    case ChunkKind::kImage: return "image";
    case ChunkKind::kIndex: return "index";
  }
  return "unknown";
}

}  // namespace volmem

namespace volmem::trace_detail {

void encode_chunk_header(const ChunkHeader& h, unsigned char* out) {
  std::memcpy(out, kChunkMagic, 4);
  out[4] = h.kind;
  out[5] = h.codec;
  put_le(out + 6, h.reserved, 2);
  put_le(out + 8, h.ordinal, 4);
  put_le(out + 12, h.frame, 4);
  put_le(out + 16, h.stored, 8);
  put_le(out + 24, h.raw, 8);
  put_le(out + 32, h.payload_hash, 8);
  put_le(out + 40, XXH3_64bits(out, 40), 8);
}

const char* decode_chunk_header(const unsigned char* in, ChunkHeader* h) {
  if (std::memcmp(in, kChunkMagic, 4) != 0) return "no chunk magic (not at a chunk boundary)";
  if (get_le(in + 40, 8) != XXH3_64bits(in, 40)) return "chunk header checksum mismatch";
  h->kind = in[4];
  h->codec = in[5];
  h->reserved = static_cast<uint16_t>(get_le(in + 6, 2));
  h->ordinal = static_cast<uint32_t>(get_le(in + 8, 4));
  h->frame = static_cast<uint32_t>(get_le(in + 12, 4));
  h->stored = get_le(in + 16, 8);
  h->raw = get_le(in + 24, 8);
  h->payload_hash = get_le(in + 32, 8);
  if (h->kind < uint8_t(ChunkKind::kHeader) || h->kind > uint8_t(ChunkKind::kIndex)) return "unknown chunk kind";
  if (h->codec != kCodecZstd) return "unknown compression codec";
  if (h->raw > kMaxRawBytes) return "chunk raw length too large";
  return nullptr;
}

namespace {
std::string frame_text(uint32_t frame) { return frame == kNoFrame ? "-" : std::to_string(frame); }
}  // namespace

std::string chunk_place(std::optional<uint32_t> ordinal, uint32_t frame) {
  return "chunk " + (ordinal ? std::to_string(*ordinal) : std::string("-")) + " (frame " + frame_text(frame) + ")";
}

std::string hex64(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace volmem::trace_detail
