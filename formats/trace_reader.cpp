// FORMAT.md §8 (reading), §5 INDEX and §6 (footer): TraceReader opens a trace, checks its file
// header, header chunk, footer and index, and reads single chunks by pread for any frame, so seeking
// and selective decoding cost only the chunks asked for. Apart from the writer because the two share
// only the layout and the checks; the recovery scan (§9) is in trace_recovery.cpp.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>
#include <zstd.h>

#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/wire_format_lite.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <new>
#include <optional>

#include "chunk_format.h"
#include "frame_summary.h"
#include "need_lists.h"
#include "status.h"
#include "trace_codec.h"
#include "trace_io.h"
#include "trace_reader_impl.h"
#include "trace_validate.h"

namespace volmem {

using namespace trace_detail;

namespace {

// Thread-local zstd decompression context: read_frame may run on several threads at once.
ZSTD_DCtx* thread_dctx() {
  struct Holder {
    ZSTD_DCtx* ctx = ZSTD_createDCtx();
    ~Holder() { ZSTD_freeDCtx(ctx); }
  };
  thread_local Holder holder;
  if (!holder.ctx) throw std::bad_alloc();
  return holder.ctx;
}

// What may follow a stored payload's first zstd frame (FORMAT.md §4): nothing, or in a SUBCUBE chunk
// (since 1.2) one Need-lists skippable frame that ends the payload. `stream` is the first frame's
// length. Returns nullptr or the problem. Every zstd decoder skips skippable frames, so without this
// check a payload could carry any number of them unnoticed.
const char* trailer_problem(ChunkKind kind, Bytes stored, size_t stream) {
  if (stream == stored.size) return nullptr;
  const size_t rest = stored.size - stream;
  const unsigned char* skip = reinterpret_cast<const unsigned char*>(stored.data + stream);
  if (kind != ChunkKind::kSubcube) return "data after the payload's zstd frame";
  if (rest < 8 || get_le(skip, 4) != kNeedSkippableMagic || get_le(skip + 4, 4) != rest - 8)
    return "Need lists: the data after the stream's zstd frame is not one Need-lists skippable frame";
  return nullptr;
}

// Per-thread buffers: read_frame may run on several threads at once.
Buffer& stored_buffer() {
  thread_local Buffer b;
  return b;
}
Buffer& raw_buffer() {
  thread_local Buffer b;
  return b;
}

}  // namespace

bool TraceReader::Impl::read_at(uint64_t off, void* buf, size_t n) const {
  char* p = static_cast<char*>(buf);
  size_t done = 0;
  while (done < n) {
    const ssize_t r = ::pread(fd, p + done, n - done, off_t(off + done));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw sys_error(path, "", "read failed", errno);
    if (r == 0) break;
    done += size_t(r);
  }
  counters.bytes_read += done;
  return done == n;
}

const char* TraceReader::Impl::read_chunk_header(uint64_t off, ChunkHeader* h) const {
  unsigned char head[kChunkHeaderBytes];
  if (off + kChunkHeaderBytes > file_size || !read_at(off, head, sizeof head)) return "truncated: chunk header cut off";
  if (const char* why = decode_chunk_header(head, h)) return why;
  if (h->stored > file_size - off - kChunkHeaderBytes) return "truncated: chunk payload runs past the end of the file";
  return nullptr;
}

const char* TraceReader::Impl::read_chunk_raw(uint64_t off, ChunkHeader* h, Bytes* stored) const {
  if (const char* why = read_chunk_header(off, h)) return why;
  char* buf = stored_buffer().get(size_t(h->stored) + 1);
  if (!read_at(off + kChunkHeaderBytes, buf, size_t(h->stored)))
    return "truncated: chunk payload runs past the end of the file";
  if (XXH3_64bits(buf, size_t(h->stored)) != h->payload_hash) return "payload checksum mismatch";
  *stored = Bytes{buf, size_t(h->stored)};
  return nullptr;
}

Bytes TraceReader::Impl::decompress(const ChunkLocation& c, const ChunkHeader& h, Bytes stored) const {
  char* raw = raw_buffer().get(size_t(h.raw) + 1);
  const size_t n = ZSTD_decompressDCtx(thread_dctx(), raw, size_t(h.raw), stored.data, stored.size);
  if (ZSTD_isError(n)) fail_at(c, std::string("zstd: ") + ZSTD_getErrorName(n));
  if (n != h.raw) fail_at(c, "decompressed size differs from the chunk header");
  const size_t frame = ZSTD_findFrameCompressedSize(stored.data, stored.size);
  if (ZSTD_isError(frame)) fail_at(c, std::string("zstd: ") + ZSTD_getErrorName(frame));
  if (const char* why = trailer_problem(c.kind, stored, frame)) fail_at(c, why);
  counters.chunks_decompressed[size_t(c.kind)] += 1;
  return Bytes{raw, n};
}

void TraceReader::Impl::check_against_index(const ChunkLocation& c, const ChunkHeader& h) const {
  if (h.kind != uint8_t(c.kind) || h.ordinal != c.ordinal || h.frame != c.frame || h.stored != c.stored_bytes ||
      h.raw != c.raw_bytes)
    fail_at(c, "chunk header disagrees with the index");
}

Bytes TraceReader::Impl::load_stored(const ChunkLocation& c, ChunkHeader* h) const {
  Bytes stored;
  if (const char* why = read_chunk_raw(c.offset, h, &stored)) fail_at(c, why);
  counters.chunks_read[size_t(c.kind)] += 1;
  check_against_index(c, *h);
  return stored;
}

Bytes TraceReader::Impl::load_bytes(const ChunkLocation& c) const {
  ChunkHeader h;
  const Bytes stored = load_stored(c, &h);
  return decompress(c, h, stored);
}

void TraceReader::Impl::load(const ChunkLocation& c, google::protobuf::MessageLite* msg) const {
  const Bytes raw = load_bytes(c);
  if (!msg->ParseFromArray(raw.data, int(raw.size)))
    fail_at(c, std::string("payload is not a valid ") + chunk_kind_name(c.kind) + " message");
}

void TraceReader::Impl::open_file() {
  fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw sys_error(path, "", "cannot open", errno);
  struct stat st;
  if (::fstat(fd, &st) != 0) throw sys_error(path, "", "cannot stat", errno);
  if (S_ISDIR(st.st_mode)) throw Error(path, "", "is a directory, not a trace file");
  file_size = uint64_t(st.st_size);
}

void TraceReader::Impl::read_file_header() {
  unsigned char fh[kFileHeaderBytes] = {};
  const size_t have = size_t(std::min<uint64_t>(file_size, sizeof fh));
  read_at(0, fh, have);
  if (have == 0) fail(0, kNoFrame, "empty file, not a volmem trace");
  if (std::memcmp(fh, kFileMagic, std::min<size_t>(have, 8)) != 0) fail(0, kNoFrame, "not a volmem trace (bad magic)");
  if (have < sizeof fh) fail(0, kNoFrame, "truncated: file header cut off");
  const uint32_t major = uint32_t(get_le(fh + 8, 2)), minor = uint32_t(get_le(fh + 10, 2));
  const uint32_t flags = uint32_t(get_le(fh + 12, 4));
  if (major != kFormatMajor)
    fail(0, kNoFrame, "unsupported format major version " + std::to_string(major) + " (this reader reads " +
                          std::to_string(kFormatMajor) + ".x)");
  if (flags & kIncompatibleFlagsMask) fail(0, kNoFrame, "unsupported format flags " + hex64(flags));
  (void)minor;  // a newer minor only adds fields and chunk contents this reader may ignore
}

void TraceReader::Impl::read_header_chunk() {
  ChunkHeader h;
  Bytes stored;
  if (const char* why = read_chunk_raw(kFileHeaderBytes, &h, &stored)) fail(0, kNoFrame, why);
  if (h.kind != uint8_t(ChunkKind::kHeader) || h.ordinal != 0 || h.frame != kNoFrame)
    fail(0, kNoFrame, "first chunk is not the header chunk");
  counters.chunks_read[size_t(ChunkKind::kHeader)] += 1;
  ChunkLocation c{ChunkKind::kHeader, kNoFrame, kFileHeaderBytes, h.stored, h.raw, 0};
  const Bytes raw = decompress(c, h, stored);
  if (!header.ParseFromArray(raw.data, int(raw.size))) fail(0, kNoFrame, "payload is not a valid header message");
  if (header.has_format_major() && header.format_major() != kFormatMajor)
    fail(0, kNoFrame, "header chunk says format major " + std::to_string(header.format_major()) +
                          ", file header says " + std::to_string(kFormatMajor));
  chunks.push_back(c);
}

std::optional<std::string> TraceReader::Impl::load_index() {
  const uint64_t first_after_header = chunks[0].offset + kChunkHeaderBytes + chunks[0].stored_bytes;
  if (file_size < first_after_header + kChunkHeaderBytes + kFooterBytes) return "file too short for index and footer";
  unsigned char footer[kFooterBytes];
  if (!read_at(file_size - kFooterBytes, footer, sizeof footer)) return "footer unreadable";
  if (std::memcmp(footer + 24, kFooterMagic, 8) != 0) return "no footer magic at the end of the file";
  if (get_le(footer + 16, 8) != XXH3_64bits(footer, 16)) return "footer checksum mismatch";
  const uint64_t index_offset = get_le(footer, 8), index_length = get_le(footer + 8, 8);
  if (index_offset < first_after_header || index_length < kChunkHeaderBytes ||
      index_offset > file_size - kFooterBytes || index_length != file_size - kFooterBytes - index_offset)
    return "footer points outside the file";
  ChunkHeader h;
  Bytes stored;
  if (const char* why = read_chunk_raw(index_offset, &h, &stored)) return std::string("index chunk: ") + why;
  if (h.kind != uint8_t(ChunkKind::kIndex) || h.frame != kNoFrame || kChunkHeaderBytes + h.stored != index_length)
    return "footer does not point at an index chunk";
  counters.chunks_read[size_t(ChunkKind::kIndex)] += 1;
  index_ordinal = h.ordinal;
  ChunkLocation ic{ChunkKind::kIndex, kNoFrame, index_offset, h.stored, h.raw, h.ordinal};
  const Bytes raw = decompress(ic, h, stored);
  pb::TraceIndex index;
  if (!index.ParseFromArray(raw.data, int(raw.size))) return "index payload is not a valid index message";

  // The index passed its checksum, so inconsistencies in it are a writer bug: report, do not guess.
  if (index.chunks_size() != int(h.ordinal)) fail_at(ic, "index lists " + std::to_string(index.chunks_size()) +
                                                          " chunks but is chunk " + std::to_string(h.ordinal));
  uint64_t expect_offset = kFileHeaderBytes;
  for (int i = 0; i < index.chunks_size(); ++i) {
    const pb::TraceIndex::ChunkEntry& e = index.chunks(i);
    const std::string entry = "index entry " + std::to_string(i) + ": ";
    if (e.kind() < uint32_t(ChunkKind::kHeader) || e.kind() >= uint32_t(ChunkKind::kIndex)) fail_at(ic, entry + "bad chunk kind");
    if (e.offset() != expect_offset) fail_at(ic, entry + "chunks are not contiguous");
    if (e.offset() + kChunkHeaderBytes > index_offset ||
        e.stored_bytes() > index_offset - e.offset() - kChunkHeaderBytes || e.raw_bytes() > kMaxRawBytes)
      fail_at(ic, entry + "chunk length out of range");
    if (i == 0) {
      if (e.kind() != uint32_t(ChunkKind::kHeader) || e.stored_bytes() != chunks[0].stored_bytes ||
          e.raw_bytes() != chunks[0].raw_bytes)
        fail_at(ic, entry + "does not describe the header chunk");
    } else {
      chunks.push_back(ChunkLocation{ChunkKind(e.kind()), e.frame(), e.offset(), e.stored_bytes(), e.raw_bytes(), uint32_t(i)});
    }
    expect_offset = e.offset() + kChunkHeaderBytes + e.stored_bytes();
  }
  if (expect_offset != index_offset) fail_at(ic, "index does not reach the index chunk");
  index_frames(true);
  if (index.frame_count() != frames.size())
    fail_at(ic, "frame count mismatch: index says " + std::to_string(index.frame_count()) + ", lists " +
                    std::to_string(frames.size()));
  if (header.has_frame_count() && header.frame_count() != frames.size())
    fail_at(ic, "frame count mismatch: header announces " + std::to_string(header.frame_count()) + " frames, index lists " +
                    std::to_string(frames.size()));
  return std::nullopt;
}

// Groups chunks[1..] into frames: each frame starts with FRAME_INFO, then at most one chunk of each
// stream kind. From the index a violation is an error; from the recovery scan the caller pre-filters.
void TraceReader::Impl::index_frames(bool from_index) {
  frames.clear();
  for (size_t i = 1; i < chunks.size(); ++i) {
    const ChunkLocation& c = chunks[i];
    if (c.kind == ChunkKind::kHeader) fail_at(c, "second header chunk");
    if (c.kind == ChunkKind::kFrameInfo) {
      if (c.frame != frames.size()) fail_at(c, "frame info out of order (expected frame " + std::to_string(frames.size()) + ")");
      frames.push_back(FrameChunks{});
      frames.back().info = int(i);
      continue;
    }
    if (frames.empty() || c.frame != frames.size() - 1) fail_at(c, "stream chunk outside its frame");
    int* slot = c.kind == ChunkKind::kSubcube ? &frames.back().subcube
                : c.kind == ChunkKind::kVoxel ? &frames.back().voxel
                                              : &frames.back().image;
    if (*slot >= 0) fail_at(c, std::string("second ") + chunk_kind_name(c.kind) + " chunk in the frame");
    *slot = int(i);
  }
  if (!from_index) return;
  for (size_t f = 0; f < frames.size(); ++f) {
    const ChunkLocation& c = chunks[size_t(frames[f].info)];
    if (header_lists(header, "subcube") && frames[f].subcube < 0) fail_at(c, "frame lacks the sub-cube stream the header lists");
    if (header_lists(header, "voxel") && frames[f].voxel < 0) fail_at(c, "frame lacks the voxel stream the header lists");
  }
}

TraceReader::TraceReader(std::string path) : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.path = std::move(path);
  r.open_file();
  r.read_file_header();
  r.read_header_chunk();
  if (std::optional<std::string> why = r.load_index()) r.recover(*why);
}

TraceReader::~TraceReader() {
  if (impl_ && impl_->fd >= 0) ::close(impl_->fd);
}

const std::string& TraceReader::path() const { return impl_->path; }
const pb::TraceHeader& TraceReader::header() const { return impl_->header; }
uint32_t TraceReader::frame_count() const { return uint32_t(impl_->frames.size()); }
bool TraceReader::index_recovered() const { return impl_->recovered; }
const std::string& TraceReader::recovery_note() const { return impl_->note; }
void TraceReader::require_intact() const {
  if (impl_->recovered)
    throw Error(impl_->path, "index", "the trace is damaged or incomplete (" + impl_->note + "); re-record it");
  if (impl_->header.frame_count() > frame_count())
    throw Error(impl_->path, "index", "the header announces " + std::to_string(impl_->header.frame_count()) +
                                          " frames but only " + std::to_string(frame_count()) + " are present");
}
const std::vector<ChunkLocation>& TraceReader::chunks() const { return impl_->chunks; }
const ReadCounters& TraceReader::counters() const { return impl_->counters; }

namespace {
void check_frame_number(const TraceReader::Impl& r, uint32_t frame) {
  if (frame >= r.frames.size())
    r.fail(std::nullopt, frame, "no such frame (trace has " + std::to_string(r.frames.size()) + ")");
}
}  // namespace

void TraceReader::verify_frame_chunks(uint32_t frame) const {
  const Impl& r = *impl_;
  check_frame_number(r, frame);
  const auto& f = r.frames[frame];
  for (const int i : {f.info, f.subcube, f.voxel, f.image}) {
    if (i < 0) continue;
    ChunkHeader h;
    r.load_stored(r.chunks[size_t(i)], &h);
  }
}

void TraceReader::verify_frame_chunk_headers(uint32_t frame) const {
  const Impl& r = *impl_;
  check_frame_number(r, frame);
  const auto& f = r.frames[frame];
  for (const int i : {f.info, f.subcube, f.voxel, f.image}) {
    if (i < 0) continue;
    const ChunkLocation& c = r.chunks[size_t(i)];
    ChunkHeader h;
    if (const char* why = r.read_chunk_header(c.offset, &h)) r.fail_at(c, why);
    r.check_against_index(c, h);
  }
}

pb::FrameInfo TraceReader::read_frame_info(uint32_t frame) const {
  const Impl& r = *impl_;
  check_frame_number(r, frame);
  const ChunkLocation& c = r.chunks[size_t(r.frames[frame].info)];
  pb::FrameInfo info;
  r.load(c, &info);
  if (info.frame() != frame) r.fail_at(c, "frame info names frame " + std::to_string(info.frame()));
  return info;
}

namespace {
void put_varint(std::string* out, uint64_t v) {
  for (; v >= 0x80; v >>= 7) out->push_back(char(uint8_t(v) | 0x80));
  out->push_back(char(v));
}

// A FrameSummary's fields walked as protobuf fields (what a parse would refuse, this refuses too),
// its segment_rows (field 1; 0 when absent) into *rows. False if malformed.
bool walk_summary(const uint8_t* data, uint64_t length, uint32_t* rows) {
  namespace wfl = google::protobuf::internal;
  google::protobuf::io::CodedInputStream in(data, int(length));
  *rows = 0;
  for (;;) {
    const int start = in.CurrentPosition();
    const uint32_t tag = in.ReadTag();
    if (tag == 0) return uint64_t(start) == length;  // the end, or a malformed tag before it
    if (tag == wfl::WireFormatLite::MakeTag(pb::FrameSummary::kSegmentRowsFieldNumber, wfl::WireFormatLite::WIRETYPE_VARINT)) {
      if (!in.ReadVarint32(rows)) return false;
    } else if (!wfl::WireFormatLite::SkipField(&in, tag)) {
      return false;
    }
  }
}

// FRAME_INFO's payload without the summaries the caller does not want: its top-level fields copied
// as they are, a field 9 (summary) only if with_summary, a field 10 (a segment cut) whole only if its
// segment_rows (FrameSummary field 1) is `keep_rows`, else reduced to that segment_rows. False if the
// payload does not parse as protobuf fields (the caller then reports it as an invalid message).
bool frame_info_without_summaries(Bytes raw, bool with_summary, uint32_t keep_rows, std::string* out) {
  namespace wfl = google::protobuf::internal;
  using google::protobuf::io::CodedInputStream;
  constexpr int kSummary = pb::FrameInfo::kSummaryFieldNumber, kCut = pb::FrameInfo::kSegmentSummariesFieldNumber;
  const auto* data = reinterpret_cast<const uint8_t*>(raw.data);
  CodedInputStream in(data, int(raw.size));
  out->clear();
  for (;;) {
    const int start = in.CurrentPosition();
    const uint32_t tag = in.ReadTag();
    if (tag == 0) return start == int(raw.size);
    const int field = int(wfl::WireFormatLite::GetTagFieldNumber(tag));
    const bool summary_field = (field == kSummary || field == kCut) &&
                               wfl::WireFormatLite::GetTagWireType(tag) == wfl::WireFormatLite::WIRETYPE_LENGTH_DELIMITED;
    bool keep = true;
    if (summary_field) {
      uint64_t length = 0;
      if (!in.ReadVarint64(&length) || length > raw.size - size_t(in.CurrentPosition())) return false;
      const int body = in.CurrentPosition();
      uint32_t rows = 0;  // FrameSummary.segment_rows
      // a summary parsed below is checked by the parse; one left out is walked, so that a malformed
      // one is refused here as read_frame_info(frame) refuses it
      if (field == kSummary) {
        keep = with_summary;
        if (!keep && !walk_summary(data + body, length, &rows)) return false;
      } else {
        if (!walk_summary(data + body, length, &rows)) return false;
        keep = rows != 0 && rows == keep_rows;
        if (!keep) {  // the cut's place and height only
          std::string stub;
          if (rows != 0) {
            put_varint(&stub, wfl::WireFormatLite::MakeTag(pb::FrameSummary::kSegmentRowsFieldNumber,
                                                            wfl::WireFormatLite::WIRETYPE_VARINT));
            put_varint(&stub, rows);
          }
          put_varint(out, tag);
          put_varint(out, stub.size());
          *out += stub;
        }
      }
      if (!in.Skip(int(length))) return false;
    } else if (!wfl::WireFormatLite::SkipField(&in, tag)) {
      return false;
    }
    if (keep) out->append(raw.data + start, size_t(in.CurrentPosition() - start));
  }
}
}  // namespace

pb::FrameInfo TraceReader::read_frame_info(uint32_t frame, bool with_summary, uint32_t segment_rows) const {
  const Impl& r = *impl_;
  check_frame_number(r, frame);
  const ChunkLocation& c = r.chunks[size_t(r.frames[frame].info)];
  const Bytes raw = r.load_bytes(c);
  thread_local std::string kept;
  pb::FrameInfo info;
  if (!frame_info_without_summaries(raw, with_summary, segment_rows, &kept) ||
      !info.ParseFromString(kept))
    r.fail_at(c, std::string("payload is not a valid ") + chunk_kind_name(c.kind) + " message");
  if (info.frame() != frame) r.fail_at(c, "frame info names frame " + std::to_string(info.frame()));
  return info;
}

FrameTrace TraceReader::read_frame(uint32_t frame, StreamSelection streams) const {
  FrameTrace t;
  read_frame_into(frame, streams, t);
  return t;
}

void TraceReader::read_frame_into(uint32_t frame, StreamSelection streams, FrameTrace& t) const {
  const Impl& r = *impl_;
  t.rows.clear();
  t.touches.clear();
  t.runs.clear();
  t.need_units.clear();  // this path never reads the Need lists: a reused frame must not keep another's
  t.need.clear();
  t.has_subcubes = t.has_voxels = t.has_need = false;
  t.subcube_edge = 0;
  t.info = read_frame_info(frame);
  const Impl::FrameChunks& fc = r.frames[frame];
  try {
    if (streams.subcubes && fc.subcube >= 0) {
      const ChunkLocation& c = r.chunks[size_t(fc.subcube)];
      uint32_t named = 0;
      decode_subcubes(r.load_bytes(c), t, &named);
      if (named != frame) r.fail_at(c, "stream names frame " + std::to_string(named));
    }
    if (streams.voxels && fc.voxel >= 0) {
      const ChunkLocation& c = r.chunks[size_t(fc.voxel)];
      uint32_t named = 0;
      decode_voxels(r.load_bytes(c), t, t.has_subcubes, &named);
      if (named != frame) r.fail_at(c, "stream names frame " + std::to_string(named));
      if (!t.has_subcubes) t.subcube_edge = r.header.renderer().subcube_edge();
    }
    assign_sample_begins(t);
    validate_frame_against(t, t.info, r.header, true);
  } catch (const StreamProblem& p) {
    const int slot = p.where == ChunkKind::kSubcube ? fc.subcube : p.where == ChunkKind::kVoxel ? fc.voxel : fc.info;
    r.fail_at(r.chunks[size_t(slot >= 0 ? slot : fc.info)], p.what);
  }
}

bool TraceReader::read_frame_need_lists(uint32_t frame, FrameTrace& t) const {
  const Impl& r = *impl_;
  t.rows.clear();
  t.touches.clear();
  t.runs.clear();
  t.need_units.clear();
  t.need.clear();
  t.has_subcubes = t.has_voxels = t.has_need = false;
  t.subcube_edge = r.header.renderer().subcube_edge();
  t.info = read_frame_info(frame);
  if (t.info.has_summary() || t.info.segment_summaries_size() > 0) validate_frame_summary(t.info, r.path);
  const Impl::FrameChunks& fc = r.frames[frame];
  for (const int i : {fc.voxel, fc.image}) {
    if (i < 0) continue;
    ChunkHeader h;
    r.load_stored(r.chunks[size_t(i)], &h);
  }
  if (fc.subcube < 0) return false;
  const ChunkLocation& c = r.chunks[size_t(fc.subcube)];
  ChunkHeader h;
  const Bytes stored = r.load_stored(c, &h);
  // The stream's zstd frame, then (1.2) the skippable frame holding the Need lists' zstd frame.
  const size_t stream = ZSTD_findFrameCompressedSize(stored.data, stored.size);
  if (ZSTD_isError(stream)) r.fail_at(c, std::string("zstd: ") + ZSTD_getErrorName(stream));
  if (stream == stored.size) return false;
  if (const char* why = trailer_problem(c.kind, stored, stream)) r.fail_at(c, why);
  const size_t rest = stored.size - stream;
  const char* inner = stored.data + stream + 8;
  const unsigned long long raw = ZSTD_getFrameContentSize(inner, rest - 8);
  if (raw == ZSTD_CONTENTSIZE_ERROR || raw == ZSTD_CONTENTSIZE_UNKNOWN || raw > kMaxRawBytes)
    r.fail_at(c, "Need lists: zstd frame without a valid content size");
  // exactly one frame: ZSTD_decompressDCtx would also take (and skip) a skippable frame behind it
  const size_t inner_frame = ZSTD_findFrameCompressedSize(inner, rest - 8);
  if (ZSTD_isError(inner_frame) || inner_frame != rest - 8)
    r.fail_at(c, "Need lists: the skippable frame holds more than one zstd frame");
  char* out = raw_buffer().get(size_t(raw) + 1);
  const size_t n = ZSTD_decompressDCtx(thread_dctx(), out, size_t(raw), inner, rest - 8);
  if (ZSTD_isError(n)) r.fail_at(c, std::string("Need lists: zstd: ") + ZSTD_getErrorName(n));
  if (n != raw) r.fail_at(c, "Need lists: decompressed size differs from the zstd frame header");
  r.counters.need_lists_decompressed += 1;
  uint64_t named = 0;
  if (const char* why = decode_need_lists(Bytes{out, n}, t.info, r.path, t, &named))
    r.fail_at(c, std::string("Need lists: ") + why);
  if (named != frame) r.fail_at(c, "Need lists name frame " + std::to_string(named));
  validate_need_lists(t, t.info, subcube_grid_count(r.header, t.subcube_edge), r.path);
  return true;
}

bool TraceReader::has_image(uint32_t frame) const {
  check_frame_number(*impl_, frame);
  return impl_->frames[frame].image >= 0;
}

Image TraceReader::read_image(uint32_t frame) const {
  const Impl& r = *impl_;
  check_frame_number(r, frame);
  if (r.frames[frame].image < 0) r.fail(std::nullopt, frame, "frame has no reference image");
  const ChunkLocation& c = r.chunks[size_t(r.frames[frame].image)];
  pb::ImageData data;
  r.load(c, &data);
  if (data.frame() != frame) r.fail_at(c, "image names frame " + std::to_string(data.frame()));
  if (data.channels() != 4) r.fail_at(c, "image has " + std::to_string(data.channels()) + " channels, expected 4");
  const uint64_t values = uint64_t(data.width()) * data.height() * 4;
  if (data.rgba_f32().size() != values * 4) r.fail_at(c, "image byte count does not match its size");
  Image img;
  img.width = data.width();
  img.height = data.height();
  img.rgba.resize(size_t(values));
  std::memcpy(img.rgba.data(), data.rgba_f32().data(), data.rgba_f32().size());
  return img;
}

void TraceReader::validate(const FrameTrace& frame) const {
  const Impl& r = *impl_;
  try {
    validate_frame_against(frame, frame.info, r.header, true);
  } catch (const StreamProblem& p) {
    const uint32_t f = frame.info.frame();
    if (f < r.frames.size()) {
      const int slot = p.where == ChunkKind::kSubcube ? r.frames[f].subcube : r.frames[f].voxel;
      if (slot >= 0) r.fail_at(r.chunks[size_t(slot)], p.what);
    }
    r.fail(std::nullopt, f, p.what);
  }
}

}  // namespace volmem
