// `tracegen info TRACE [--json]`: describe a trace file (the container's describe_trace), plus the
// framing of the image data set (RendererSettings.framing; unset, as in every FIT trace and every trace
// written before the field, reads as FIT).
// `tracegen info --volume SPEC [--json]`: describe a volume as tracegen opens it: dims, source type, the
// value range quantised to 0..65535, spacing, what the file says about orientation (NIfTI qform/sform,
// NRRD space directions) and that volmem ignores it, and the content hash a trace records.
#include <cinttypes>
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "status.h"
#include "trace_info.h"
#include "volume.h"

namespace volmem::tracegen {
namespace {

// The container's description with a "framing:" line after the renderer line (text) or a top-level
// "framing" member (JSON, before "header").
std::string describe_with_framing(const std::string& path, bool json) {
  TraceReader reader(path);
  const TraceSummary s = summarize_trace(reader);
  const pb::TraceHeader& h = reader.header();
  const bool paper = h.renderer().framing() == pb::RendererSettings::PAPER;
  if (json) {
    std::string out = format_trace_summary_json(s, h);
    const size_t at = out.find("\n  \"header\": ");
    if (at != std::string::npos)
      out.insert(at + 1, std::string("  \"framing\": \"") + (paper ? "PAPER" : "FIT") + "\",\n");
    return out;
  }
  std::string out = format_trace_summary_text(s, h);
  const std::string line =
      paper ? "framing:    paper (the paper's image data set: N^3 samples at the volume's resolution, volume cropped)\n"
            : "framing:    fit (whole volume in view, grid supersampled to the rear-spacing rule)\n";
  size_t at = out.find("\nrenderer:");
  at = at == std::string::npos ? std::string::npos : out.find('\n', at + 1);
  if (at == std::string::npos) out += line;
  else out.insert(at + 1, line);
  return out;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') out += '\\', out += char(c);
    else if (c < 0x20) {
      char u[8];
      std::snprintf(u, sizeof u, "\\u%04x", c);
      out += u;
    } else out += char(c);
  }
  return out + "\"";
}

std::string describe_volume(const std::string& spec, bool json) {
  const auto v = open_volume(spec);
  const VolumeInfo& i = v->info();
  const uint64_t hash = volume_content_hash(*v);
  char dims[64], spacing[96], range[96], hex[32];
  std::snprintf(dims, sizeof dims, "%ux%ux%u", i.dims[0], i.dims[1], i.dims[2]);
  std::snprintf(spacing, sizeof spacing, "%gx%gx%g", i.spacing[0], i.spacing[1], i.spacing[2]);
  std::snprintf(range, sizeof range, "%.9g .. %.9g", i.value_lo, i.value_hi);
  std::snprintf(hex, sizeof hex, "%016" PRIx64, hash);
  const std::string orientation =
      !i.orientation.empty() ? i.orientation
      : i.procedural          ? "none (procedural; defined on [-1,1]^3 along x, y, z)"
                              : "none in the format; voxel axes are rendered as x, y, z";
  if (json) {
    char nums[256];
    std::snprintf(nums, sizeof nums,
                  "  \"dims\": [%u, %u, %u],\n  \"value_lo\": %.17g,\n  \"value_hi\": %.17g,\n"
                  "  \"spacing\": [%.17g, %.17g, %.17g],\n",
                  i.dims[0], i.dims[1], i.dims[2], i.value_lo, i.value_hi, i.spacing[0], i.spacing[1], i.spacing[2]);
    return "{\n  \"volume\": " + json_string(spec) + ",\n" + nums + "  \"source_type\": \"" +
           voxel_type_name(i.source_type) + "\",\n  \"procedural\": " + (i.procedural ? "true" : "false") +
           ",\n  \"orientation\": " + json_string(orientation) + ",\n  \"orientation_applied\": false,\n" +
           "  \"content_hash\": \"" + hex + "\"\n}\n";
  }
  return "volume:       " + spec + "\ndims:         " + dims + "\nsource type:  " + voxel_type_name(i.source_type) +
         "\nvalue range:  " + range + " (quantised to 0..65535)\nspacing:      " + spacing +
         "\norientation:  " + orientation + "\ncontent hash: " + hex + " (XXH3-64, VolumeRef.content_hash)\n";
}

}  // namespace

void register_info_command(CLI::App& app) {
  struct State {
    std::string path, volume;
    bool json = false;
  };
  auto st = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand(
      "info", "describe a trace (versions, header, framing, frames, bytes per sample per stream) or, with --volume, "
              "a volume (dims, type, range, spacing, orientation, content hash)");
  auto* trace = cmd->add_option("trace", st->path, "trace file");
  auto* volume = cmd->add_option("--volume", st->volume, "describe this volume spec instead of a trace");
  trace->excludes(volume);
  cmd->add_flag("--json", st->json, "one JSON object instead of text");
  cmd->callback([st] {
    if (st->path.empty() && st->volume.empty()) throw Error("", "info", "give a trace file or --volume SPEC");
    std::fputs((st->volume.empty() ? describe_with_framing(st->path, st->json) : describe_volume(st->volume, st->json)).c_str(),
               stdout);
  });
}

}  // namespace volmem::tracegen
