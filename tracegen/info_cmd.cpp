// `tracegen info TRACE [--json]`: describe a trace file (the container's describe_trace), plus the
// framing of the image data set (RendererSettings.framing; unset, as in every FIT trace and every trace
// written before the field, reads as FIT).
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "trace_info.h"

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

}  // namespace

void register_info_command(CLI::App& app) {
  struct State {
    std::string path;
    bool json = false;
  };
  auto st = std::make_shared<State>();
  CLI::App* cmd = app.add_subcommand("info", "describe a trace: versions, header, framing, frames, bytes per sample per stream");
  cmd->add_option("trace", st->path, "trace file")->required();
  cmd->add_flag("--json", st->json, "one JSON object instead of text");
  cmd->callback([st] { std::fputs(describe_with_framing(st->path, st->json).c_str(), stdout); });
}

}  // namespace volmem::tracegen
