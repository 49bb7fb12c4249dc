// FORMAT.md §12 (writing) and §13 (writer API): TraceWriter, which lays out the file of §2 from the
// byte layout of chunk_format.h, the stream encoders and the validation. Apart from the reader
// because the two share only the layout and the checks, never state.
#include <xxhash.h>
#include <zstd.h>

#include <bit>
#include <cstring>
#include <exception>
#include <functional>
#include <future>

#include "chunk_format.h"
#include "frame_summary.h"
#include "need_lists.h"
#include "output_file.h"
#include "status.h"
#include "trace_codec.h"
#include "trace_io.h"
#include "trace_validate.h"

namespace volmem {

using namespace trace_detail;

// What add_frame_with_need_lists's job computed: nothing for a frame without the sub-cube stream, else
// (computed) the Need lists, encoded into Impl::need_raw, the slice summary and the segment cuts.
struct ComputedSummaries {
  bool computed = false;
  pb::FrameSummary slices;
  std::vector<pb::FrameSummary> cuts;
};

struct TraceWriter::Impl {
  std::string path;
  std::unique_ptr<OutputFile> out;  // output_file.h: temporary + rename, or a stream written directly
  pb::TraceHeader header;
  uint64_t offset = 0;
  uint32_t next_ordinal = 0;
  uint32_t frames = 0;
  uint64_t total_samples = 0;
  std::vector<ChunkLocation> chunks;
  ZSTD_CCtx* cctx = nullptr;
  std::string raw;       // serialized payload, reused
  // The sub-cube stream's, compressed while it is encoded (before FRAME_INFO is written), reused
  ZSTD_CCtx* subcube_cctx = nullptr;
  Buffer subcube_compressed;
  std::string need_raw;  // serialized Need lists of the frame (FORMAT.md §5), reused
  Buffer compressed;     // reused
  // The voxel stream's, encoded and compressed on a second thread while the sub-cube stream is (add_frame)
  ZSTD_CCtx* voxel_cctx = nullptr;
  std::string voxel_raw;
  Buffer voxel_compressed;
  bool finished = false;
  bool broken = false;   // a write failed: the temporary file is inconsistent, refuse further work
  ComputedSummaries last_summaries;  // add_frame_with_need_lists's, of the last frame

  // add_frame's work; need_job (may be empty) computes the frame's Need lists and summaries meanwhile.
  void add(const FrameTrace& frame, const Image* reference, NeedListsFrom need_lists,
           const std::function<ComputedSummaries()>& need_job);

  // Runs on destruction of the writer and when its constructor throws: an unfinished recording
  // never leaves its temporary file behind.
  ~Impl() {
    // out's destructor removes an uncommitted temporary file
    ZSTD_freeCCtx(cctx);
    ZSTD_freeCCtx(voxel_cctx);
    ZSTD_freeCCtx(subcube_cctx);
  }

  [[noreturn]] void fail(const std::string& place, const std::string& what) const { throw Error(path, place, what); }

  void write_all(const void* data, size_t n) {
    const char* p = static_cast<const char*>(data);
    try {
      out->write(p, n);
    } catch (const Error&) {
      broken = true;
      throw;
    }
  }

  void write_chunk(ChunkKind kind, uint32_t frame, const google::protobuf::MessageLite& msg) {
    const std::string place = chunk_place(next_ordinal, frame);
    if (!msg.SerializeToString(&raw)) fail(place, "cannot serialise chunk");
    const size_t n = compress_chunk(raw, cctx, compressed, place);
    write_compressed_chunk(kind, frame, compressed.bytes.get(), n, raw.size());
  }
  // Compresses `in` into `into` with `context`; returns the payload's size. Touches no other member
  // (add_frame runs it for two streams at once); `place` names the chunk in errors.
  size_t compress_chunk(const std::string& in, ZSTD_CCtx* context, Buffer& into, const std::string& place) const {
    if (in.size() > kMaxRawBytes) fail(place, "chunk larger than 2 GiB");
    const size_t bound = ZSTD_compressBound(in.size());
    // Room for a larger next frame: a buffer that grows is new memory, every page of it faulted in again
    // (room never written costs nothing)
    if (into.capacity < bound) into.get(bound + bound / 2);
    const size_t n = ZSTD_compressCCtx(context, into.bytes.get(), bound, in.data(), in.size(), kZstdLevel);
    if (ZSTD_isError(n)) fail(place, std::string("zstd: ") + ZSTD_getErrorName(n));
    return n;
  }
  // Appends `trailer` (the Need lists of a SUBCUBE chunk, FORMAT.md §5 "Need lists") to the n payload
  // bytes in `into`: a zstd skippable frame holding its zstd frame, which a decompressor skips, so the
  // chunk's raw_length and decompressed bytes stay the stream's, as for 1.0 readers. Returns the
  // payload's new size.
  size_t append_trailer(const std::string& trailer, ZSTD_CCtx* context, Buffer& into, size_t n,
                        const std::string& place) const {
    if (trailer.size() > kMaxRawBytes) fail(place, "Need lists larger than 2 GiB");
    const size_t bound = 8 + ZSTD_compressBound(trailer.size());
    reserve_keeping(into, n, n + bound);
    char* out = into.bytes.get();
    const size_t m = ZSTD_compressCCtx(context, out + n + 8, bound - 8, trailer.data(), trailer.size(), kZstdLevel);
    if (ZSTD_isError(m)) fail(place, std::string("zstd: ") + ZSTD_getErrorName(m));
    unsigned char* skip = reinterpret_cast<unsigned char*>(out + n);
    put_le(skip, kNeedSkippableMagic, 4);
    put_le(skip + 4, m, 4);
    return n + 8 + m;
  }
  // Room for `need` bytes in `into`, keeping its first `used` (with room for a larger next frame).
  static void reserve_keeping(Buffer& into, size_t used, size_t need) {
    if (into.capacity >= need) return;
    Buffer bigger;
    char* p = bigger.get(need + need / 2);
    if (used) std::memcpy(p, into.bytes.get(), used);
    std::swap(into, bigger);
  }
  // The frame's sub-cube stream, encoded and compressed as it is produced (encode_subcubes_streamed):
  // no buffer holds the whole message (~170 MB for a 512^3 paper frame), only its zstd frame, which is
  // small; the message is encode_subcubes's, its length pledged, so the frame carries its content size
  // (FORMAT.md §1). Into subcube_compressed with subcube_cctx; returns the frame's size, *raw the
  // message's.
  size_t compress_streamed_subcubes(const FrameTrace& frame, uint64_t* raw, const std::string& place) {
    ZSTD_CCtx* z = subcube_cctx;
    for (const size_t r : {ZSTD_CCtx_reset(z, ZSTD_reset_session_and_parameters),
                           ZSTD_CCtx_setParameter(z, ZSTD_c_compressionLevel, kZstdLevel)})
      if (ZSTD_isError(r)) fail(place, std::string("zstd: ") + ZSTD_getErrorName(r));
    const std::function<void(uint64_t)> begin = [&](uint64_t length) {
      if (length > kMaxRawBytes) fail(place, "chunk larger than 2 GiB");
      const size_t r = ZSTD_CCtx_setPledgedSrcSize(z, length);
      if (ZSTD_isError(r)) fail(place, std::string("zstd: ") + ZSTD_getErrorName(r));
    };
    Buffer& into = subcube_compressed;
    size_t used = 0;
    auto run = [&](ZSTD_inBuffer& in, ZSTD_EndDirective mode) {
      for (;;) {
        reserve_keeping(into, used, used + ZSTD_CStreamOutSize());
        ZSTD_outBuffer out{into.bytes.get(), into.capacity, used};
        const size_t left = ZSTD_compressStream2(z, &out, &in, mode);
        if (ZSTD_isError(left)) fail(place, std::string("zstd: ") + ZSTD_getErrorName(left));
        used = out.pos;
        if (mode == ZSTD_e_end ? left == 0 : in.pos == in.size) return;
      }
    };
    const std::function<void(const char*, size_t)> sink = [&](const char* p, size_t n) {
      ZSTD_inBuffer in{p, n, 0};
      run(in, ZSTD_e_continue);
    };
    *raw = encode_subcubes_streamed(frame, begin, sink);
    ZSTD_inBuffer none{nullptr, 0, 0};
    run(none, ZSTD_e_end);
    return used;
  }
  // Writes a compressed payload of n bytes (raw_size before compression) as the next chunk.
  void write_compressed_chunk(ChunkKind kind, uint32_t frame, const char* out, size_t n, size_t raw_size) {
    ChunkHeader h;
    h.kind = uint8_t(kind);
    h.codec = kCodecZstd;
    h.ordinal = next_ordinal;
    h.frame = frame;
    h.stored = n;
    h.raw = raw_size;
    h.payload_hash = XXH3_64bits(out, n);
    unsigned char head[kChunkHeaderBytes];
    encode_chunk_header(h, head);
    write_all(head, sizeof head);
    write_all(out, n);
    chunks.push_back(ChunkLocation{kind, frame, offset, n, raw_size, next_ordinal});
    offset += sizeof head + n;
    ++next_ordinal;
  }
};

namespace {
// Gives a reused message buffer room for about `bytes` (an estimate, generous: the encoders still grow it
// if they must) before a frame's stream is encoded into it. Growing from the last frame's size instead
// would copy the message (and fault in fresh pages) at every doubling through a 512^3 frame's ~170 MB;
// room reserved and never written costs nothing (a large allocation is its own mapping, its untouched
// pages are never faulted in). The half extra spares the next, slightly larger frame a move.
void reserve_room(std::string& buffer, size_t bytes) {
  if (buffer.capacity() >= bytes) return;
  buffer.clear();  // nothing to copy into the new buffer
  buffer.reserve(bytes + bytes / 2);
}
}  // namespace

TraceWriter::TraceWriter(std::string path, const pb::TraceHeader& header) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = std::move(path);
  w.header = header;
  w.header.set_format_major(kFormatMajor);
  w.header.set_format_minor(kFormatMinor);
  const pb::VolumeRef& v = header.volume();
  if (v.dim_x() < 2 || v.dim_y() < 2 || v.dim_z() < 2)
    w.fail("header", "volume dimensions missing (dim_x, dim_y, dim_z must each be >= 2)");
  w.cctx = ZSTD_createCCtx();
  w.voxel_cctx = ZSTD_createCCtx();
  w.subcube_cctx = ZSTD_createCCtx();
  if (!w.cctx || !w.voxel_cctx || !w.subcube_cctx) throw std::bad_alloc();
  w.out = std::make_unique<OutputFile>(w.path, /*durable=*/true);
  unsigned char fh[kFileHeaderBytes];
  std::memcpy(fh, kFileMagic, 8);
  put_le(fh + 8, kFormatMajor, 2);
  put_le(fh + 10, kFormatMinor, 2);
  put_le(fh + 12, 0, 4);  // flags
  w.write_all(fh, sizeof fh);
  w.offset = sizeof fh;
  w.write_chunk(ChunkKind::kHeader, kNoFrame, w.header);
}

TraceWriter::~TraceWriter() = default;  // Impl::~Impl removes an unfinished temporary file

void TraceWriter::add_frame(const FrameTrace& frame, const Image* reference, NeedListsFrom need_lists) {
  impl_->add(frame, reference, need_lists, nullptr);
}

void TraceWriter::add_frame_with_need_lists(FrameTrace& frame, const Image* reference, NeedListsScratch& scratch,
                                            const std::vector<uint32_t>& segment_rows) {
  // Reads the frame's rows, touches, runs and info and writes need_raw (encoded unit by unit: the frame's
  // Need entries are never held at once), which Impl::add touches only after the job is done.
  Impl& w = *impl_;
  impl_->add(frame, reference, NeedListsFrom::kComputed, [&w, &frame, &scratch, &segment_rows] {
    ComputedSummaries s;
    if (!frame.has_subcubes) return s;
    compute_encoded_need_lists(frame, &scratch, &s.slices, w.need_raw);
    s.computed = true;
    for (const uint32_t rows : segment_rows)
      if (segments_cut_slices(frame.info, rows)) s.cuts.push_back(compute_frame_summary(frame, rows));
    return s;
  });
  // The caller's frame carries the summaries that were written, as if it had computed them itself.
  if (impl_->last_summaries.computed) {  // replacing any the frame carried (as the file's FRAME_INFO does)
    *frame.info.mutable_summary() = impl_->last_summaries.slices;
    frame.info.clear_segment_summaries();
    for (pb::FrameSummary& cut : impl_->last_summaries.cuts) *frame.info.add_segment_summaries() = std::move(cut);
  }
}

void TraceWriter::Impl::add(const FrameTrace& frame, const Image* reference, NeedListsFrom need_lists,
                            const std::function<ComputedSummaries()>& need_job) {
  Impl& w = *this;
  w.last_summaries = ComputedSummaries{};
  const std::string place = "frame " + std::to_string(w.frames);
  if (w.finished || !w.out) w.fail(place, "add_frame after finish");
  if (w.broken) w.fail(place, "an earlier write failed; the recording cannot continue");
  if (frame.info.frame() != w.frames)
    w.fail(place, "frame info says frame " + std::to_string(frame.info.frame()) + " (frames must be added in order)");
  if (header_lists(w.header, "subcube") && !frame.has_subcubes) w.fail(place, "header lists the sub-cube stream but the frame has none");
  if (header_lists(w.header, "voxel") && !frame.has_voxels) w.fail(place, "header lists the voxel stream but the frame has none");
  if (reference && reference->rgba.size() != uint64_t(reference->width) * reference->height * 4)
    w.fail(place, "reference image has the wrong number of values");
  // Fill what the caller left unset (counts, hashes) from the frame itself, then validate everything:
  // a trace the reader would refuse is never written.
  pb::FrameInfo info = frame.info;
  uint64_t samples = 0;
  for (const RowRecord& r : frame.rows) samples += r.sample_count;
  if (!info.has_sample_count()) info.set_sample_count(samples);
  if (!info.has_row_count() && (frame.has_subcubes || frame.has_voxels)) info.set_row_count(uint32_t(frame.rows.size()));
  if (frame.has_subcubes && !info.has_subcube_touch_count()) info.set_subcube_touch_count(frame.touches.size());
  if (need_job) {  // its summaries replace any the frame carried
    info.clear_summary();
    info.clear_segment_summaries();
  }
  // A frame is written whole or, once one of its chunks is in the file, never: a failure after that
  // point breaks the recording (a retried frame would follow a stray chunk), one before it writes nothing.
  struct BreakIfUnwinding {
    Impl& w;
    uint32_t first_ordinal;
    int exceptions = std::uncaught_exceptions();
    ~BreakIfUnwinding() {
      if (std::uncaught_exceptions() > exceptions && w.next_ordinal != first_ordinal) w.broken = true;
    }
  } break_if_unwinding{w, w.next_ordinal};
  // The Need lists and summaries (need_job) are computed on a thread of their own while this one hashes,
  // validates and encodes the sub-cube stream: both only read the rows and touches. The job's future is
  // waited for on every path out of this function (it reads the frame).
  std::future<ComputedSummaries> need_summaries;
  if (need_job) need_summaries = std::async(std::launch::async, need_job);
  struct WaitFor {
    std::future<ComputedSummaries>& f;
    ~WaitFor() {
      if (f.valid()) f.wait();
    }
  } wait_for_need_job{need_summaries};
  size_t subcube_payload = 0;      // bytes of the sub-cube stream's zstd frame in subcube_compressed
  uint64_t subcube_raw_bytes = 0;  // of its message
  try {
    // A hash computed here from the frame itself needs no second computation to check it; one the caller
    // gave is checked against the frame (validate_frame_against).
    // The two hashes are computed at once (two threads: each is one sequential pass over its stream).
    const bool given_subcube_hash = info.has_subcube_hash(), given_voxel_hash = info.has_voxel_hash();
    std::future<uint64_t> voxel_hash;
    if (frame.has_voxels && !given_voxel_hash)
      voxel_hash = std::async(std::launch::async, [&frame] { return hash_voxel_stream(frame); });
    if (frame.has_subcubes && !given_subcube_hash) info.set_subcube_hash(hash_subcube_stream(frame));
    if (voxel_hash.valid()) info.set_voxel_hash(voxel_hash.get());
    validate_frame_against(frame, info, w.header, false, given_subcube_hash, given_voxel_hash);
    // The sub-cube stream is encoded before the Need lists are waited for (its chunk comes after
    // FRAME_INFO, which carries their summary).
    if (frame.has_subcubes) {
      subcube_payload = w.compress_streamed_subcubes(frame, &subcube_raw_bytes, chunk_place(w.next_ordinal + 1, w.frames));
    }
    if (need_summaries.valid()) {
      w.last_summaries = need_summaries.get();
      if (w.last_summaries.computed) {
        *info.mutable_summary() = w.last_summaries.slices;
        for (const pb::FrameSummary& cut : w.last_summaries.cuts) *info.add_segment_summaries() = cut;
        validate_frame_summary(info, "");  // as validate_frame_against checks a summary the caller gave
      }
    }
    const bool has_need = frame.has_need || w.last_summaries.computed;
    if (has_need) {
      if (!frame.has_subcubes) w.fail(place, "Need lists without the sub-cube stream (they ride in its chunk)");
      // The reader checks the lists' ids against the grid of the header's edge (it reads them without the
      // stream, so it knows no other): without it, or with another, the file would be refused.
      const pb::RendererSettings& r = w.header.renderer();
      if (!r.has_subcube_edge())
        w.fail(place, "renderer.subcube_edge: the frame carries Need lists but the header gives no sub-cube edge "
                      "(readers check the lists' ids against it); set it to the frame's " +
                          std::to_string(frame.subcube_edge));
      if (r.subcube_edge() != frame.subcube_edge)
        w.fail(place, "renderer.subcube_edge: the header's " + std::to_string(r.subcube_edge()) +
                          " differs from the frame's subcube_edge " + std::to_string(frame.subcube_edge) +
                          " (readers check the Need lists' ids against the header's)");
#ifdef NDEBUG
      constexpr bool kCheckComputed = false;
#else
      constexpr bool kCheckComputed = true;
#endif
      const uint64_t grid = subcube_grid_count(w.header, r.subcube_edge());
      if (!w.last_summaries.computed) {
        if (need_lists == NeedListsFrom::kGiven || kCheckComputed) validate_need_lists(frame, info, grid, w.path);
        encode_need_lists(frame, w.need_raw);  // sizes need_raw itself
      } else if (kCheckComputed) {  // debug builds: the encoded lists read back as a reader reads them
        FrameTrace lists;
        uint64_t named = 0;
        if (const char* why = decode_need_lists(Bytes{w.need_raw.data(), w.need_raw.size()}, info, w.path, lists, &named))
          w.fail(place, std::string("encoded Need lists do not read back: ") + why);
        if (named != w.frames) w.fail(place, "encoded Need lists name frame " + std::to_string(named));
        validate_need_lists(lists, info, grid, w.path);
      }
    }
    // Every check and the SUBCUBE payload (stream and Need lists) before the frame's first chunk is written
    size_t subcube_bytes = subcube_payload;
    if (has_need)
      subcube_bytes = w.append_trailer(w.need_raw, w.subcube_cctx, w.subcube_compressed, subcube_payload,
                                       chunk_place(w.next_ordinal + 1, w.frames));
    w.write_chunk(ChunkKind::kFrameInfo, w.frames, info);
    // The voxel stream is encoded and compressed on a second thread while the sub-cube stream is; the
    // chunks are written in the same order (sub-cube, voxel) with the same bytes (zstd's output depends
    // only on the input and the level).
    const uint32_t voxel_ordinal = w.next_ordinal + (frame.has_subcubes ? 1 : 0);
    std::future<size_t> voxel_payload;
    if (frame.has_voxels) {
      voxel_payload = std::async(std::launch::async, [&w, &frame, voxel_ordinal] {
        reserve_room(w.voxel_raw, 40 * frame.rows.size() + 4 * frame.runs.size());
        encode_voxels(frame, w.voxel_raw);
        return w.compress_chunk(w.voxel_raw, w.voxel_cctx, w.voxel_compressed,
                                chunk_place(voxel_ordinal, w.frames));
      });
    }
    try {
      if (frame.has_subcubes)
        w.write_compressed_chunk(ChunkKind::kSubcube, w.frames, w.subcube_compressed.bytes.get(), subcube_bytes,
                                 subcube_raw_bytes);
    } catch (...) {
      if (voxel_payload.valid()) voxel_payload.wait();  // it uses w's buffers: never leave it running
      throw;
    }
    if (voxel_payload.valid()) {
      const size_t n = voxel_payload.get();
      w.write_compressed_chunk(ChunkKind::kVoxel, w.frames, w.voxel_compressed.bytes.get(), n, w.voxel_raw.size());
    }
    w.total_samples += info.sample_count();
  } catch (const StreamProblem& p) {
    w.fail(place + " (" + chunk_kind_name(p.where) + " stream)", p.what);
  } catch (const Error& e) {
    if (!e.file().empty()) throw;
    w.fail(place + (e.place().empty() ? "" : ", " + e.place()), e.problem());
  }
  if (reference) {
    const uint64_t values = uint64_t(reference->width) * reference->height * 4;  // checked above
    pb::ImageData img;
    img.set_frame(w.frames);
    img.set_width(reference->width);
    img.set_height(reference->height);
    img.set_channels(4);
    std::string* bytes = img.mutable_rgba_f32();
    bytes->resize(values * 4);
    static_assert(std::endian::native == std::endian::little, "image bytes are stored little-endian");
    std::memcpy(bytes->data(), reference->rgba.data(), bytes->size());
    w.write_chunk(ChunkKind::kImage, w.frames, img);
  }
  ++w.frames;
}

void TraceWriter::finish() {
  Impl& w = *impl_;
  if (w.finished) return;
  if (w.broken) w.fail("", "an earlier write failed; the recording cannot be finished");
  if (w.header.has_frame_count() && w.header.frame_count() != w.frames)
    w.fail("", "header announces " + std::to_string(w.header.frame_count()) + " frames but " +
                   std::to_string(w.frames) + " were added");
  w.broken = true;  // until the rename succeeds: a failed finish() cannot be retried on a half-written tail
  pb::TraceIndex index;
  for (const ChunkLocation& c : w.chunks) {
    pb::TraceIndex::ChunkEntry* e = index.add_chunks();
    e->set_kind(uint32_t(c.kind));
    e->set_frame(c.frame);
    e->set_offset(c.offset);
    e->set_stored_bytes(c.stored_bytes);
    e->set_raw_bytes(c.raw_bytes);
  }
  index.set_frame_count(w.frames);
  index.set_total_samples(w.total_samples);
  const uint64_t index_offset = w.offset;
  w.write_chunk(ChunkKind::kIndex, kNoFrame, index);
  unsigned char footer[kFooterBytes];
  put_le(footer, index_offset, 8);
  put_le(footer + 8, w.offset - index_offset, 8);
  put_le(footer + 16, XXH3_64bits(footer, 16), 8);
  std::memcpy(footer + 24, kFooterMagic, 8);
  w.write_all(footer, sizeof footer);
  w.out->commit();  // fsync, rename (a regular file), fsync of the directory; or close (a stream)
  w.finished = true;
}

}  // namespace volmem
