// write_trace: turns a plain list of sample positions, as any renderer can print one, into a volmem
// trace that `replay run` accepts like a tracegen recording. It is the worked example of the writer API
// (FORMAT.md §Writer API for other renderers): FrameBuilder derives the rows, run masks, sub-cube
// first touches, counts and hashes; TraceWriter writes the container.
//
// Input: CSV with a header row naming the columns (any order, extra columns ignored):
//   slice,row,x,y,z          required: render order slice, scanline, sample position
//   frame                    optional (default 0); frames must appear in order 0, 1, 2, ...
//   column                   optional: the sample's column in the scanline (exact rows without guessing)
//   sample                   optional: lines with the same (frame, sample) are one sample (so the
//                            8-lines-per-sample output of `tracegen export --format csv` reads directly)
// Positions are fixed point with 16 fraction bits by default (--units fixed) or decimal voxel
// coordinates (--units voxel, rounded to the nearest 1/65536). Lines starting with '#' are comments.
//
//   write_trace --input samples.csv --volume marschner-lobb:size=64 --out foreign.trace
//   write_trace --input - --dims 64x64x64 --subcube-edge 4 --out foreign.trace < samples.csv
//   write_trace --input export.csv --like original.trace --out copy.trace   (camera, geometry, images)
#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli_main.h"
#include "status.h"
#include "trace_builder.h"
#include "trace_io.h"
#include "volume.h"

namespace {

using volmem::Error;

struct Columns {
  int frame = -1, slice = -1, row = -1, column = -1, sample = -1, x = -1, y = -1, z = -1;
  size_t count = 0;
};

// Splits a CSV line on commas into views (no quoting: every field is a number).
void split(const std::string& line, std::vector<std::string_view>& out) {
  out.clear();
  size_t start = 0;
  for (size_t i = 0; i <= line.size(); ++i)
    if (i == line.size() || line[i] == ',') {
      size_t a = start, b = i;
      while (a < b && (line[a] == ' ' || line[a] == '\t')) ++a;
      while (b > a && (line[b - 1] == ' ' || line[b - 1] == '\t' || line[b - 1] == '\r')) --b;
      out.emplace_back(line.data() + a, b - a);
      start = i + 1;
    }
}

Columns parse_header(const std::string& file, const std::string& line) {
  std::vector<std::string_view> f;
  split(line, f);
  Columns c;
  c.count = f.size();
  for (size_t i = 0; i < f.size(); ++i) {
    const std::string_view n = f[i];
    int* slot = n == "frame" ? &c.frame : n == "slice" ? &c.slice : n == "row" ? &c.row
              : n == "column" ? &c.column : n == "sample" ? &c.sample : n == "x" ? &c.x
              : n == "y" ? &c.y : n == "z" ? &c.z : nullptr;
    if (slot) *slot = int(i);
  }
  for (auto [idx, name] : {std::pair{c.slice, "slice"}, {c.row, "row"}, {c.x, "x"}, {c.y, "y"}, {c.z, "z"}})
    if (idx < 0)
      throw Error(file, "line 1", std::string("header has no '") + name + "' column (needs slice,row,x,y,z)");
  return c;
}

int64_t integer(const std::string& file, uint64_t line, std::string_view s, const char* what) {
  int64_t v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty())
    throw Error(file, "line " + std::to_string(line), std::string(what) + " '" + std::string(s) + "' is not an integer");
  return v;
}

int64_t position(const std::string& file, uint64_t line, std::string_view s, bool voxel_units, const char* what) {
  if (!voxel_units) return integer(file, line, s, what);
  double v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty() || !std::isfinite(v))
    throw Error(file, "line " + std::to_string(line), std::string(what) + " '" + std::string(s) + "' is not a number");
  return std::llround(v * double(volmem::kFixedOne));
}

struct Options {
  std::string input, out, volume, dims, like, units = "fixed";
  uint32_t subcube_edge = 4;
  bool quiet = false;
};


// The header of the new trace: copied from --like, or made from --volume / --dims and --subcube-edge.
volmem::pb::TraceHeader make_header(const Options& o, const volmem::TraceReader* like, uint32_t dims[3]) {
  volmem::pb::TraceHeader h;
  if (like) {
    h = like->header();
  } else if (!o.volume.empty()) {
    auto vol = volmem::open_volume(o.volume);
    const volmem::VolumeInfo& vi = vol->info();
    auto* v = h.mutable_volume();
    v->set_spec(o.volume);
    v->set_dim_x(vi.dims[0]);
    v->set_dim_y(vi.dims[1]);
    v->set_dim_z(vi.dims[2]);
    v->set_voxel_type(volmem::voxel_type_name(vi.source_type));
    v->set_value_lo(vi.value_lo);
    v->set_value_hi(vi.value_hi);
    v->set_spacing_x(vi.spacing[0]);
    v->set_spacing_y(vi.spacing[1]);
    v->set_spacing_z(vi.spacing[2]);
    h.mutable_renderer()->set_subcube_edge(o.subcube_edge);
  } else {
    unsigned x = 0, y = 0, z = 0;
    char tail = 0;
    if (std::sscanf(o.dims.c_str(), "%ux%ux%u%c", &x, &y, &z, &tail) != 3)
      throw Error("", "--dims", "'" + o.dims + "' is not XxYxZ");
    auto* v = h.mutable_volume();
    v->set_dim_x(x);
    v->set_dim_y(y);
    v->set_dim_z(z);
    h.mutable_renderer()->set_subcube_edge(o.subcube_edge);
  }
  dims[0] = h.volume().dim_x();
  dims[1] = h.volume().dim_y();
  dims[2] = h.volume().dim_z();
  h.set_format_major(volmem::kFormatMajor);
  h.set_format_minor(volmem::kFormatMinor);
  h.set_tool_version(std::string(VOLMEM_VERSION) + " (examples/write_trace)");
  h.clear_levels();
  h.add_levels("subcube");
  h.add_levels("voxel");
  if (!like) h.mutable_path()->set_name("foreign renderer (write_trace)");
  return h;
}

// Reads the sample list into finished frames (a frame's rows and runs are small: the list itself is
// streamed, never held).
std::vector<volmem::FrameTrace> read_frames(const Options& o, std::istream& in, const uint32_t dims[3],
                                            uint32_t n, volmem::FrameBuilder::Stats* stats) {
  const std::string file = o.input == "-" ? "<stdin>" : o.input;
  const bool voxel_units = o.units == "voxel";
  std::vector<volmem::FrameTrace> frames;
  volmem::FrameBuilder builder(0, dims, n);
  std::string line;
  std::vector<std::string_view> f;
  Columns c;
  bool have_header = false;
  uint64_t line_no = 0;
  int64_t frame = 0, last_sample = -1;
  bool frame_has_samples = false;
  auto finish_frame = [&] {
    frames.push_back(builder.finish());
    const auto& s = builder.stats();
    stats->progression_rows = s.progression_rows;
    stats->split_scanlines = s.split_scanlines;
    stats->inherited_steps = s.inherited_steps;
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    if (!have_header) {
      c = parse_header(file, line);
      have_header = true;
      continue;
    }
    split(line, f);
    if (f.size() != c.count)
      throw Error(file, "line " + std::to_string(line_no),
                  std::to_string(f.size()) + " fields, the header has " + std::to_string(c.count));
    const int64_t fr = c.frame >= 0 ? integer(file, line_no, f[c.frame], "frame") : 0;
    if (fr != frame) {
      if (fr != frame + 1)
        throw Error(file, "line " + std::to_string(line_no),
                    "frame " + std::to_string(fr) + " after frame " + std::to_string(frame) + ": frames must be 0, 1, 2, ...");
      finish_frame();
      builder.set_frame(uint32_t(fr));
      frame = fr;
      last_sample = -1;
    }
    if (c.sample >= 0) {  // several lines (references) of one sample: keep the first
      const int64_t s = integer(file, line_no, f[c.sample], "sample");
      if (s == last_sample) continue;
      last_sample = s;
    }
    const int64_t slice = integer(file, line_no, f[c.slice], "slice");
    const int64_t row = integer(file, line_no, f[c.row], "row");
    const int64_t column = c.column >= 0 ? integer(file, line_no, f[c.column], "column") : volmem::kUnknownColumn;
    if (slice < 0 || slice > UINT32_MAX || row < 0 || row > UINT32_MAX || column > UINT32_MAX)
      throw Error(file, "line " + std::to_string(line_no), "slice, row or column out of range");
    const int64_t x = position(file, line_no, f[c.x], voxel_units, "x");
    const int64_t y = position(file, line_no, f[c.y], voxel_units, "y");
    const int64_t z = position(file, line_no, f[c.z], voxel_units, "z");
    try {
      builder.add_sample(uint32_t(slice), uint32_t(row), column, x, y, z);
    } catch (const Error& e) {
      throw Error(file, "line " + std::to_string(line_no), e.problem(), e.kind());
    }
    frame_has_samples = true;
  }
  if (!have_header) throw Error(file, "", "empty input: expected a header row and samples");
  if (frame_has_samples || frames.empty()) finish_frame();
  return frames;
}

// A foreign renderer gives no slice geometry; record at least the grid it implies.
void fill_geometry(volmem::FrameTrace& t) {
  uint32_t width = 0, height = 0, slices = 0;
  for (const volmem::RowRecord& r : t.rows) {
    height = std::max(height, r.v + 1);
    slices = std::max(slices, r.slice + 1);
    if (r.run_count) {
      const volmem::ColumnRun& last = t.runs[r.run_begin + r.run_count - 1];
      width = std::max(width, last.begin + last.length);
    }
  }
  auto* g = t.info.mutable_geometry();
  g->set_grid_width(width);
  g->set_grid_height(height);
  g->set_slice_count(slices);
}

int run(const Options& o) {
  if (o.volume.empty() && o.dims.empty() && o.like.empty())
    throw Error("", "options", "give --volume SPEC, --dims XxYxZ or --like TRACE");
  if (o.units != "fixed" && o.units != "voxel") throw Error("", "--units", "'" + o.units + "' (valid: fixed, voxel)");
  if (!o.like.empty() && (!o.volume.empty() || !o.dims.empty()))  // --like copies the volume: say so, don't ignore
    throw Error("", o.volume.empty() ? "--dims " + o.dims : "--volume " + o.volume,
                "--like " + o.like + " copies that trace's volume; give --like or --volume/--dims, not both");
  std::unique_ptr<volmem::TraceReader> like;
  if (!o.like.empty()) like = std::make_unique<volmem::TraceReader>(o.like);
  uint32_t dims[3];
  volmem::pb::TraceHeader header = make_header(o, like.get(), dims);
  const uint32_t n = header.renderer().subcube_edge();

  std::ifstream file;
  std::istream* in = &std::cin;
  if (o.input != "-") {
    file.open(o.input);
    if (!file) throw Error(o.input, "", "cannot open input");
    in = &file;
  }
  volmem::FrameBuilder::Stats stats;
  std::vector<volmem::FrameTrace> frames = read_frames(o, *in, dims, n, &stats);
  header.set_frame_count(uint32_t(frames.size()));

  volmem::TraceWriter writer(o.out, header);
  uint64_t samples = 0, rows = 0;
  for (volmem::FrameTrace& t : frames) {
    const uint32_t f = t.info.frame();
    volmem::Image image;
    bool have_image = false;
    if (like && f < like->frame_count()) {
      // same render, different writer: camera, geometry and reference image come from the original
      const volmem::pb::FrameInfo orig = like->read_frame_info(f);
      *t.info.mutable_camera() = orig.camera();
      *t.info.mutable_geometry() = orig.geometry();
      if (like->has_image(f)) {
        image = like->read_image(f);
        have_image = true;
      }
    } else {
      fill_geometry(t);
    }
    samples += t.sample_count();
    rows += t.rows.size();
    writer.add_frame(t, have_image ? &image : nullptr);
  }
  writer.finish();

  // Prove the file is what a reader expects: reopen and decode every frame (validates counts, hashes,
  // ranges exactly as replay will).
  volmem::TraceReader check(o.out);
  for (uint32_t f = 0; f < check.frame_count(); ++f) check.read_frame(f, volmem::StreamSelection{});
  if (!o.quiet)
    std::fprintf(stderr,
                 "write_trace: %s: %zu frames, %llu samples, %llu rows (%llu progression rows, %llu split "
                 "scanlines, %llu single-sample rows with an inherited step)\n",
                 o.out.c_str(), frames.size(), (unsigned long long)samples,
                 (unsigned long long)rows,
                 (unsigned long long)stats.progression_rows, (unsigned long long)stats.split_scanlines,
                 (unsigned long long)stats.inherited_steps);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"write_trace: a volmem trace from a plain list of sample positions (a foreign renderer's output)"};
  Options o;
  app.add_option("--input", o.input, "CSV of samples with a header row (slice,row,x,y,z[,frame,column,sample]); - = stdin")
      ->required();
  app.add_option("--out", o.out, "trace to write")->required();
  app.add_option("--volume", o.volume, "volume spec the samples were taken from (sets the header's volume)");
  app.add_option("--dims", o.dims, "volume dimensions XxYxZ when there is no volume spec");
  app.add_option("--subcube-edge", o.subcube_edge, "sub-cube edge n for the sub-cube stream (even, >= 2)")
      ->capture_default_str();
  app.add_option("--like", o.like, "copy header, cameras, geometry and reference images from this trace");
  app.add_option("--units", o.units, "positions as 'fixed' (16 fraction bits) or 'voxel' (decimal)")
      ->capture_default_str();
  app.add_flag("--quiet", o.quiet, "no summary on stderr");
  return volmem::run_cli(app, argc, argv, [&] { return run(o); });
}
