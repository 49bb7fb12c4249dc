// `tracegen info`: summary of a trace from its header, index and FRAME_INFO chunks only (stream chunks
// are never read, so info on a multi-gigabyte trace costs a few kilobytes of reads).
#include "trace_info.h"

#include <google/protobuf/util/json_util.h>

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "json_io.h"
#include "json_text.h"
#include "status.h"

namespace volmem {
namespace {

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// JSON number for a double (never "nan"/"inf": bytes per sample is 0 for an empty trace).
std::string json_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string header_json(const pb::TraceHeader& header) {
  google::protobuf::util::JsonPrintOptions opt;
  opt.preserve_proto_field_names = true;
  std::string out;
  if (!google::protobuf::util::MessageToJsonString(header, &out, opt).ok()) return "{}";
  return unquote_int64_fields(out, header.GetDescriptor());  // counts as JSON numbers, like the rest
}

}  // namespace

TraceSummary summarize_trace(const TraceReader& reader) {
  TraceSummary s;
  s.path = reader.path();
  s.format_major = reader.header().format_major();
  s.format_minor = reader.header().format_minor();
  s.frame_count = reader.frame_count();
  s.index_recovered = reader.index_recovered();
  s.recovery_note = reader.recovery_note();
  for (uint32_t f = 0; f < s.frame_count; ++f) {
    const pb::FrameInfo info = reader.read_frame_info(f);
    s.total_samples += info.sample_count();
    s.total_rows += info.row_count();
    s.total_touches += info.subcube_touch_count();
  }
  ChunkKindSummary kinds[kChunkKinds];
  for (const ChunkLocation& c : reader.chunks()) {
    ChunkKindSummary& k = kinds[size_t(c.kind)];
    k.kind = c.kind;
    k.chunks += 1;
    k.stored_bytes += c.stored_bytes;
    k.raw_bytes += c.raw_bytes;
  }
  std::error_code ec;
  s.file_bytes = std::filesystem::file_size(s.path, ec);
  if (ec) s.file_bytes = 0;
  for (int i = 1; i < kChunkKinds; ++i) {
    ChunkKindSummary& k = kinds[i];
    if (!k.chunks) continue;
    if (s.total_samples) {
      k.stored_bytes_per_sample = double(k.stored_bytes) / double(s.total_samples);
      k.raw_bytes_per_sample = double(k.raw_bytes) / double(s.total_samples);
    }
    s.kinds.push_back(k);
  }
  return s;
}

std::string format_trace_summary_text(const TraceSummary& s, const pb::TraceHeader& h) {
  std::ostringstream o;
  o << "trace:      " << s.path << " (" << s.file_bytes << " bytes)\n";
  o << "format:     " << s.format_major << "." << s.format_minor << " (this reader: " << kFormatMajor << "."
    << kFormatMinor << ")   written by volmem " << (h.tool_version().empty() ? "?" : h.tool_version()) << "\n";
  const pb::VolumeRef& v = h.volume();
  o << "volume:     " << v.spec() << "  " << v.dim_x() << "x" << v.dim_y() << "x" << v.dim_z() << " "
    << v.voxel_type() << "\n";
  if (v.has_resolved_spec()) o << "  recorded at " << v.resolved_spec() << " (replay opens this one)\n";
  const pb::RendererSettings& r = h.renderer();
  o << "renderer:   sub-cube edge " << r.subcube_edge() << ", image " << r.image_width() << "x" << r.image_height()
    << ", slice spacing " << r.slice_spacing() << (r.early_termination() ? ", early termination" : "")
    << (r.space_leaping() ? ", space leaping" : "") << (r.shadows() ? ", shadows" : "") << "\n";
  o << "path:       " << (h.path().name().empty() ? "(unnamed)" : h.path().name())
    << (h.path().has_orbit() ? " (orbit)" : h.path().has_fly() ? " (fly-through)" : "") << ", transfer function "
    << (h.transfer().name().empty() ? "(unnamed)" : h.transfer().name()) << " with " << h.transfer().points_size()
    << " points\n";
  o << "levels:     ";
  for (int i = 0; i < h.levels_size(); ++i) o << (i ? ", " : "") << h.levels(i);
  o << (h.levels_size() ? "" : "(none listed)") << "\n";
  o << "frames:     " << s.frame_count;
  if (h.has_frame_count() && h.frame_count() != s.frame_count) o << " (header announced " << h.frame_count() << ")";
  o << "\n";
  o << "samples:    " << s.total_samples << " in " << s.total_rows << " rows, " << s.total_touches
    << " sub-cube first touches\n";
  o << "index:      " << (s.index_recovered ? s.recovery_note : "ok") << "\n";
  o << "chunks:     kind         count   stored bytes      raw bytes   stored B/sample   raw B/sample\n";
  for (const ChunkKindSummary& k : s.kinds) {
    char line[200];
    std::snprintf(line, sizeof line, "            %-10s %7llu %14llu %14llu %17s %14s\n", chunk_kind_name(k.kind),
                  (unsigned long long)k.chunks, (unsigned long long)k.stored_bytes, (unsigned long long)k.raw_bytes,
                  fixed(k.stored_bytes_per_sample, 4).c_str(), fixed(k.raw_bytes_per_sample, 4).c_str());
    o << line;
  }
  return o.str();
}

std::string format_trace_summary_json(const TraceSummary& s, const pb::TraceHeader& h) {
  std::ostringstream o;
  o << "{\n";
  o << "  \"path\": " << json_quote(s.path) << ",\n";
  o << "  \"file_bytes\": " << s.file_bytes << ",\n";
  o << "  \"format_major\": " << s.format_major << ",\n";
  o << "  \"format_minor\": " << s.format_minor << ",\n";
  o << "  \"reader_format_major\": " << kFormatMajor << ",\n";
  o << "  \"reader_format_minor\": " << kFormatMinor << ",\n";
  o << "  \"tool_version\": " << json_quote(h.tool_version()) << ",\n";
  o << "  \"frame_count\": " << s.frame_count << ",\n";
  o << "  \"total_samples\": " << s.total_samples << ",\n";
  o << "  \"total_rows\": " << s.total_rows << ",\n";
  o << "  \"total_touches\": " << s.total_touches << ",\n";
  o << "  \"index_recovered\": " << (s.index_recovered ? "true" : "false") << ",\n";
  o << "  \"recovery_note\": " << json_quote(s.recovery_note) << ",\n";
  o << "  \"chunks\": [";
  for (size_t i = 0; i < s.kinds.size(); ++i) {
    const ChunkKindSummary& k = s.kinds[i];
    o << (i ? "," : "") << "\n    {\"kind\": " << json_quote(chunk_kind_name(k.kind)) << ", \"chunks\": " << k.chunks
      << ", \"stored_bytes\": " << k.stored_bytes << ", \"raw_bytes\": " << k.raw_bytes
      << ", \"stored_bytes_per_sample\": " << json_number(k.stored_bytes_per_sample)
      << ", \"raw_bytes_per_sample\": " << json_number(k.raw_bytes_per_sample) << "}";
  }
  o << "\n  ],\n";
  o << "  \"header\": " << header_json(h) << "\n";
  o << "}\n";
  return o.str();
}

std::string describe_trace(const std::string& path, bool json) {
  TraceReader reader(path);
  const TraceSummary s = summarize_trace(reader);
  return json ? format_trace_summary_json(s, reader.header()) : format_trace_summary_text(s, reader.header());
}

}  // namespace volmem
