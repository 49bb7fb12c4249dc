// `analysis profile`: a frame's per-work-unit profile as a stacked plot and a short summary (profile.h).
#include "profile.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <vector>

#include "format_util.h"
#include "json_io.h"
#include "output_file.h"
#include "plot.h"
#include "stall_causes.h"
#include "status.h"

namespace volmem::analysis {

namespace {

namespace fs = std::filesystem;

using replay::kStallCauses;
constexpr int kCauses = int(kStallCauses.size());
const char* const kCauseColours[kCauses] = {"#d62728", "#ff7f0e", "#9467bd", "#1f77b4", "#8c564b"};

uint64_t cause(const pb::StallCycles& s, int k) { return kStallCauses[size_t(k)].of(s); }

using replay::total_stalls;

std::string pct(uint64_t part, uint64_t whole) {
  return whole ? format_number(100.0 * double(part) / double(whole), 3) + "%" : "0%";
}

bool segmented_profile(const pb::FrameStats& f) {
  for (const pb::WorkUnitProfile& u : f.profile().units())
    if (u.has_segment()) return true;
  return false;
}

}  // namespace

const pb::FrameStats& profile_frame(const pb::ReplayReport& r, const std::string& path, int64_t frame) {
  if (r.frames_size() == 0) throw Error(path, "frames", "the report has no frames");
  const pb::FrameStats* f = nullptr;
  if (frame < 0) {
    f = &r.frames(0);
  } else {
    for (const pb::FrameStats& s : r.frames())
      if (s.frame() == frame) f = &s;
    if (!f)
      throw Error(path, "--frame " + std::to_string(frame),
                  "frame out of range: the report has frames " + std::to_string(r.frames(0).frame()) + " to " +
                      std::to_string(r.frames(r.frames_size() - 1).frame()));
  }
  const std::string place = "frame " + std::to_string(f->frame());
  if (!f->has_profile() || f->profile().units_size() == 0)
    throw Error(path, place, "the report has no per-work-unit profile (replay it with `replay run ... --profile`)");
  uint64_t cycles = 0, samples = 0, fills = 0, rotations = 0, by_cause[kCauses] = {};
  for (const pb::WorkUnitProfile& u : f->profile().units()) {
    cycles += u.cycles();
    samples += u.samples();
    fills += u.subcube_fills();
    rotations += u.bank_rotations();
    for (int k = 0; k < kCauses; ++k) by_cause[k] += cause(u.stall_cycles(), k);
    if (total_stalls(u.stall_cycles()) > u.cycles())
      throw Error(path, place + ", profile unit " + std::to_string(u.unit()),
                  "stall cycles " + std::to_string(total_stalls(u.stall_cycles())) + " exceed its cycles " +
                      std::to_string(u.cycles()));
  }
  auto check = [&](const char* what, uint64_t sum, uint64_t total) {
    if (sum != total)
      throw Error(path, place + ", profile", std::string("the work units' ") + what + " sum to " + std::to_string(sum) +
                                                 " but the frame's are " + std::to_string(total));
  };
  check("cycles", cycles, f->cycles());
  check("samples", samples, f->samples());
  check("subcube_fills", fills, f->subcube_fills());
  check("bank_rotations", rotations, f->bank_rotations());
  for (int k = 0; k < kCauses; ++k)
    check((std::string("stall_cycles.") + kStallCauses[size_t(k)].name).c_str(), by_cause[k], cause(f->stall_cycles(), k));
  return *f;
}

std::string profile_dat(const pb::FrameStats& f, bool segmented) {
  std::string s = "# x,unit,slice,segment,samples,cycles,busy";
  for (const replay::StallCause& c : kStallCauses) s += std::string(",") + c.name;
  s += ",subcube_fills,bank_rotations\n";
  s += std::string("# x = ") + (segmented ? "work-unit index" : "slice") +
       "; busy = cycles - stalls (the critical pipeline's samples); segment -1 = none\n";
  for (const pb::WorkUnitProfile& u : f.profile().units()) {
    const uint64_t st = total_stalls(u.stall_cycles());
    std::vector<uint64_t> cells = {segmented ? u.unit() : u.slice(), u.unit(), u.slice(), 0, u.samples(), u.cycles(),
                                   u.cycles() - st};
    for (int k = 0; k < kCauses; ++k) cells.push_back(cause(u.stall_cycles(), k));
    cells.push_back(u.subcube_fills());
    cells.push_back(u.bank_rotations());
    for (size_t i = 0; i < cells.size(); ++i) {
      if (i) s += ',';
      s += i == 3 ? (u.has_segment() ? std::to_string(u.segment()) : std::string("-1")) : std::to_string(cells[i]);
    }
    s += '\n';
  }
  return s;
}

std::string profile_gnuplot(const pb::ReplayReport& r, const pb::FrameStats& f, const std::string& stem,
                            const std::string& report_name, bool segmented) {
  const uint32_t P = std::max<uint32_t>(1, r.config().pipelines());
  // The output name can be overridden (gnuplot -e "outfile='...'"): the command renders to a temporary
  // name and renames it, so the PNG under the final name is never half-written.
  std::string preamble = gnuplot_preamble(stem + ".png", 1200, 560);
  const std::string set_output = "set output '" + stem + ".png'\n";
  const size_t at = preamble.find(set_output);
  if (at != std::string::npos)
    preamble.replace(at, set_output.size(), "if (!exists(\"outfile\")) outfile = '" + stem + ".png'\nset output outfile\n");
  std::string gp = "# Frame " + std::to_string(f.frame()) + " of " + report_name +
                   ": stall causes stacked over the work units.\n"
                   "# Rerun from this directory: gnuplot " + stem + ".gp   (reads " + stem + ".dat, writes " + stem +
                   ".png)\n" +
                   preamble +
                   "set title 'Frame " + std::to_string(f.frame()) + " (" + r.config_name() + ", " + r.fidelity() +
                   "): cycles per work unit by cause (stacked)' noenhanced\n"
                   "set xlabel '" + (segmented ? "work unit (segment-major (segment, slice) order)" : "slice") +
                   "'\nset ylabel 'cycles'\nset yrange [0:*]\n"
                   "set style fill solid 1.0 noborder\nset boxwidth 0.9 relative\n";
  // Columns: 7 busy, 8.. the causes in kStallCauses order. Drawn from the top of the stack down so each
  // layer covers the lower part of the one before it.
  std::vector<std::string> layers;
  std::string sum = "$7";
  std::vector<std::string> sums = {sum};
  for (int k = 0; k < kCauses; ++k) sums.push_back(sum += "+$" + std::to_string(8 + k));
  gp += "plot ";
  for (int k = kCauses; k >= 0; --k) {
    const std::string title = k == 0 ? "busy (samples / P, P = " + std::to_string(P) + ")" : kStallCauses[size_t(k - 1)].title;
    const std::string colour = k == 0 ? "#2ca02c" : kCauseColours[k - 1];
    gp += std::string(k == kCauses ? "'" + stem + ".dat'" : "''") + " using 1:(" + sums[size_t(k)] +
          ") with boxes lc rgb '" + colour + "' title '" + title + "'" + (k > 0 ? ", \\\n     " : "\n");
  }
  return gp;
}

std::string profile_summary(const pb::ReplayReport& r, const pb::FrameStats& f, uint32_t top) {
  const uint64_t st = total_stalls(f.stall_cycles());
  const bool seg = segmented_profile(f);
  std::string s = "frame " + std::to_string(f.frame()) + " (" + r.config_name() + ", " + r.fidelity() + "): " +
                  std::to_string(f.profile().units_size()) + (seg ? " work units (segment, slice)" : " work units (slices)") +
                  ", " + std::to_string(f.cycles()) + " cycles, " + std::to_string(st) + " stall cycles (" +
                  pct(st, f.cycles()) + ")\n  stalls:";
  for (int k = 0; k < kCauses; ++k)
    s += std::string(k ? "," : "") + " " + kStallCauses[size_t(k)].name + " " + std::to_string(cause(f.stall_cycles(), k));
  s += "\n  fills " + std::to_string(f.subcube_fills()) + ", rotations " + std::to_string(f.bank_rotations()) + "\n";
  std::vector<int> order(size_t(f.profile().units_size()));
  std::iota(order.begin(), order.end(), 0);
  auto unit_stall = [&](int i) { return total_stalls(f.profile().units(i).stall_cycles()); };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return unit_stall(a) > unit_stall(b); });
  TextTable t;
  t.header = {"unit", "slice", "segment", "cycles", "stall", "stall %", "main cause", "fills", "rotations"};
  for (size_t i = 0; i < order.size() && i < top; ++i) {
    const pb::WorkUnitProfile& u = f.profile().units(order[i]);
    const uint64_t us = unit_stall(order[i]);
    if (us == 0) break;
    int main = 0;
    for (int k = 1; k < kCauses; ++k)
      if (cause(u.stall_cycles(), k) > cause(u.stall_cycles(), main)) main = k;
    t.rows.push_back({std::to_string(u.unit()), std::to_string(u.slice()),
                      u.has_segment() ? std::to_string(u.segment()) : "-", std::to_string(u.cycles()),
                      std::to_string(us), pct(us, u.cycles()), kStallCauses[size_t(main)].name, std::to_string(u.subcube_fills()),
                      std::to_string(u.bank_rotations())});
  }
  if (t.rows.empty()) return s + "  no work unit stalled\n";
  s += "worst work units by stall cycles:\n";
  std::string table = t.to_text();
  for (size_t b = 0; b < table.size();) {  // indent the table
    const size_t e = table.find('\n', b);
    s += "  " + table.substr(b, e == std::string::npos ? std::string::npos : e - b + 1);
    b = e == std::string::npos ? table.size() : e + 1;
  }
  if (!s.empty() && s.back() != '\n') s += '\n';
  return s;
}

int run_profile(const ProfileOptions& o) {
  pb::ReplayReport r;
  try {
    read_json_file(o.report, &r);
  } catch (const Error& e) {
    throw Error(o.report, e.place().empty() ? "report" : e.place(), e.problem(), e.kind());
  }
  const pb::FrameStats& f = profile_frame(r, o.report, o.frame);
  const bool seg = segmented_profile(f);
  const std::string stem = "profile_frame" + std::to_string(f.frame());
  const DirectoryLock lock(o.out);  // creates it with its parents (output_file.h)
  const fs::path dir = fs::absolute(o.out);
  write_file_atomically((dir / (stem + ".dat")).string(), profile_dat(f, seg));
  write_file_atomically((dir / (stem + ".gp")).string(),
                        profile_gnuplot(r, f, stem, fs::path(o.report).filename().string(), seg));
  std::fputs(profile_summary(r, f, o.top).c_str(), stdout);
  if (!gnuplot_available()) {
    std::fprintf(stderr, "error: gnuplot not found on PATH (install gnuplot-nox): wrote %s/%s.dat and %s.gp, no plot\n",
                 o.out.c_str(), stem.c_str(), stem.c_str());
    return 1;
  }
  // gnuplot runs in DIR on the saved script; the PNG goes to a temporary name and is renamed into place.
  const std::string tmp = stem + ".png.tmp." + std::to_string(::getpid());
  const GnuplotRun run = run_gnuplot_in(dir.string(), stem + ".gp", "outfile='" + tmp + "'");
  std::error_code ec;
  const fs::path tmp_path = dir / tmp, png = dir / (stem + ".png");
  if (run.status != 0 || !fs::is_regular_file(tmp_path) || fs::file_size(tmp_path, ec) == 0) {
    fs::remove(tmp_path, ec);
    std::fprintf(stderr, "error: gnuplot failed on %s: %s\n", (dir / (stem + ".gp")).c_str(), run.output.c_str());
    return 1;
  }
  install_output_file(tmp_path.string(), png.string());  // output_file.h: a link's target, a FIFO...
  std::printf("wrote %s/%s.png, %s.dat, %s.gp\n", o.out.c_str(), stem.c_str(), stem.c_str(), stem.c_str());
  return 0;
}

}  // namespace volmem::analysis
