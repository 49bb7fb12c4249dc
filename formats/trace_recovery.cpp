// FORMAT.md §9: the forward scan that rebuilds the chunk list when the footer or index is missing or
// damaged, keeping the longest prefix of complete frames. Apart from the normal open path because
// it is the one place that reads a file without trusting its index, and its rules (what counts as a
// complete frame, what is reported after the damage) are easier to check on their own.
#include <string.h>

#include <algorithm>
#include <string>
#include <vector>

#include "chunk_format.h"
#include "trace_io.h"
#include "trace_reader_impl.h"
#include "trace_validate.h"

namespace volmem {

using namespace trace_detail;

// Forward scan (FORMAT.md §Recovery): walk chunk headers from the end of the header chunk; keep the
// longest prefix of complete frames; on damage, resynchronise on the chunk magic to report what lies
// beyond, but do not use it (frames must stay contiguous from 0).
void TraceReader::Impl::recover(const std::string& why) {
  chunks.resize(1);
  uint64_t pos = chunks[0].offset + kChunkHeaderBytes + chunks[0].stored_bytes;
  uint32_t expect_ordinal = 1;
  std::string damage;           // empty: no damage met so far
  uint64_t damage_at = 0;
  bool clean_end = false;
  std::vector<ChunkLocation> found;
  while (true) {
    if (pos == file_size) {
      clean_end = true;
      break;
    }
    ChunkHeader h;
    Bytes stored;
    const char* bad = read_chunk_raw(pos, &h, &stored);
    if (!bad && h.ordinal != expect_ordinal) bad = "chunk missing (ordinal gap)";
    if (bad) {
      damage = bad;
      damage_at = pos;
      break;
    }
    if (h.kind == uint8_t(ChunkKind::kIndex)) {
      clean_end = true;
      index_ordinal = h.ordinal;
      break;
    }
    found.push_back(ChunkLocation{ChunkKind(h.kind), h.frame, pos, h.stored, h.raw, h.ordinal});
    pos += kChunkHeaderBytes + h.stored;
    ++expect_ordinal;
  }
  // Keep whole frames only: a frame must start with FRAME_INFO, hold each kind at most once, carry the
  // streams the header lists and be complete (see below).
  size_t keep = 0;  // chunks of found[] in complete frames
  uint32_t frame = 0;
  size_t i = 0;
  while (i < found.size()) {
    if (found[i].kind != ChunkKind::kFrameInfo || found[i].frame != frame) break;
    size_t j = i + 1;
    bool sub = false, vox = false, ok = true, seen[kChunkKinds] = {};
    while (j < found.size() && found[j].kind != ChunkKind::kFrameInfo) {
      const ChunkLocation& c = found[j];
      if (c.frame != frame || c.kind == ChunkKind::kHeader || seen[size_t(c.kind)]) ok = false;
      seen[size_t(c.kind)] = true;
      sub |= c.kind == ChunkKind::kSubcube;
      vox |= c.kind == ChunkKind::kVoxel;
      ++j;
    }
    // Complete: the next frame begins after it, the scan ended cleanly, or it holds its IMAGE chunk,
    // which the writer always writes last in a frame.
    const bool ended = j < found.size() || clean_end || seen[size_t(ChunkKind::kImage)];
    if (!ok || !ended || (header_lists(header, "subcube") && !sub) || (header_lists(header, "voxel") && !vox)) break;
    keep = j;
    ++frame;
    i = j;
  }
  const uint32_t kept_frames = frame;
  // Resynchronise past the damage on the chunk magic, to say how much was left behind.
  uint64_t intact_after = 0;
  if (!damage.empty()) {
    uint64_t p = damage_at + 1;
    std::string window(1 << 16, '\0');
    while (p + kChunkHeaderBytes <= file_size) {
      const size_t n = size_t(std::min<uint64_t>(window.size(), file_size - p));
      if (!read_at(p, window.data(), n)) break;
      const void* hit = memmem(window.data(), n, kChunkMagic, 4);
      if (!hit) {
        p += n > 3 ? n - 3 : 1;
        continue;
      }
      p += uint64_t(static_cast<const char*>(hit) - window.data());
      ChunkHeader h;
      Bytes stored;
      if (!read_chunk_raw(p, &h, &stored)) {
        if (h.kind == uint8_t(ChunkKind::kIndex)) break;
        ++intact_after;
        p += kChunkHeaderBytes + h.stored;
      } else {
        ++p;
      }
    }
  }
  if (kept_frames == 0)
    fail(expect_ordinal, kNoFrame, "index missing/damaged (" + why + ") and no complete frame found by forward scan" +
                                       (damage.empty() ? std::string() : " (" + damage + ")"));
  chunks.insert(chunks.end(), found.begin(), found.begin() + long(keep));
  index_frames(false);
  recovered = true;
  note = "index missing/damaged (" + why + "): recovered " + std::to_string(kept_frames) + " frames by forward scan";
  if (!damage.empty())
    note += "; damage at byte " + std::to_string(damage_at) + " (" + damage + "), " + std::to_string(intact_after) +
            " intact chunks after it not used";
  if (header.has_frame_count() && header.frame_count() != kept_frames)
    note += "; header announced " + std::to_string(header.frame_count()) + " frames";
}

}  // namespace volmem
