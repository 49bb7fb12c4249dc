// Private to the formats library. The state of an open TraceReader and its chunk access (FORMAT.md
// §8), shared by trace_reader.cpp (opening, the index, reading frames) and trace_recovery.cpp (§9,
// the forward scan that rebuilds a missing or damaged index).
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "chunk_format.h"
#include "status.h"
#include "trace_io.h"

namespace volmem {

struct TraceReader::Impl {
  using ChunkHeader = trace_detail::ChunkHeader;
  using Bytes = trace_detail::Bytes;

  std::string path;
  int fd = -1;
  uint64_t file_size = 0;
  pb::TraceHeader header;
  std::vector<ChunkLocation> chunks;
  struct FrameChunks {
    int info = -1, subcube = -1, voxel = -1, image = -1;  // into chunks
  };
  std::vector<FrameChunks> frames;
  uint32_t index_ordinal = 0;  // ordinal the INDEX chunk has (or would have)
  bool recovered = false;
  std::string note;
  mutable ReadCounters counters;

  [[noreturn]] void fail(std::optional<uint32_t> ordinal, uint32_t frame, const std::string& what) const {
    throw Error(path, trace_detail::chunk_place(ordinal, frame), what);
  }
  [[noreturn]] void fail_at(const ChunkLocation& c, const std::string& what) const { fail(c.ordinal, c.frame, what); }

  // Reads exactly n bytes at off; false if the file ends first.
  bool read_at(uint64_t off, void* buf, size_t n) const;
  // Reads and checks (magic, header checksum, payload within the file) the chunk header at off;
  // nullptr or the reason it is bad.
  const char* read_chunk_header(uint64_t off, ChunkHeader* h) const;
  // Fails unless the chunk header read for c agrees with the index's entry for it.
  void check_against_index(const ChunkLocation& c, const ChunkHeader& h) const;
  // Reads the chunk header at off and its stored payload (into the thread's stored buffer); nullptr
  // or the reason it is bad.
  const char* read_chunk_raw(uint64_t off, ChunkHeader* h, Bytes* stored) const;
  // Decompresses into the thread's raw buffer; valid until the next decompress on this thread.
  Bytes decompress(const ChunkLocation& c, const ChunkHeader& h, Bytes stored) const;
  // Reads, checks and decompresses the chunk c (as listed by the index).
  Bytes load_bytes(const ChunkLocation& c) const;
  // The chunk's stored payload, its header checked against the index and its checksum verified.
  Bytes load_stored(const ChunkLocation& c, ChunkHeader* h) const;
  // ... and parses it into msg.
  void load(const ChunkLocation& c, google::protobuf::MessageLite* msg) const;

  void open_file();
  void read_file_header();
  void read_header_chunk();
  std::optional<std::string> load_index();  // nullopt: loaded; else why it is unusable
  void recover(const std::string& why);     // trace_recovery.cpp
  void index_frames(bool from_index);
};

}  // namespace volmem
