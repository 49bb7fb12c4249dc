#include "sweep_plot.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "compare.h"
#include "format_util.h"
#include "json_io.h"
#include "plot.h"
#include "stall_causes.h"

namespace fs = std::filesystem;

namespace volmem::analysis {
namespace {

using replay::kStallCauses;

double frame_ms(const pb::ReplayReport& r) { return ms_per_frame(r, double(r.totals().cycles())); }

double stall_pct(const pb::ReplayReport& r, const replay::StallCause& c) {
  const double cycles = double(r.totals().cycles());
  return cycles > 0 ? 100.0 * double(c.of(r.totals().stall_cycles())) / cycles : 0;
}

// The point's value of axis `a`.
const std::string& value_of(const SweepPoint& p, size_t a) { return p.assignments[a].second; }

// "f1=v1, f2=v2" over every axis but `skip`: the series a point belongs to in the plots of axis `skip`.
std::string series_of(const SweepPoint& p, size_t skip) {
  std::string s;
  for (size_t a = 0; a < p.assignments.size(); ++a)
    if (a != skip) s += (s.empty() ? "" : ", ") + p.assignments[a].first + "=" + p.assignments[a].second;
  return s;
}

bool all_numbers(const std::vector<std::string>& values, double* lo, double* hi) {
  *lo = 1e300;
  *hi = -1e300;
  for (const std::string& v : values) {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0') return false;
    *lo = std::min(*lo, x);
    *hi = std::max(*hi, x);
  }
  return !values.empty();
}

std::string file_stem(const std::string& field) {
  std::string s;
  for (char c : field) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '-') ? c : '_';
  return s;
}

// gnuplot single-quoted string
std::string gp_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

struct AxisScale {
  bool numeric = false, log = false;
  std::string x_of(const std::vector<std::string>& values, const std::string& v) const {
    if (numeric) return v;
    return std::to_string(std::find(values.begin(), values.end(), v) - values.begin());
  }
  // a tick at each value swept (not gnuplot's own, which puts 2.5 between 2 and 3 banks)
  std::string gnuplot(const std::vector<std::string>& values) const {
    if (!numeric) return "set xtics rotate by -30 left\nset offsets 0.3,0.3,0,0\n";
    std::string tics;
    for (const std::string& v : values) tics += (tics.empty() ? "" : ",") + v;
    return (log ? "set logscale x 2\n" : "") + std::string("set offsets graph 0.04,graph 0.04,0,0\nset xtics (") +
           tics + ")\n";
  }
  // gnuplot `using` for a column of y: numeric x, or the index with the value as tick label
  std::string using_col(int y) const {
    return numeric ? "1:" + std::to_string(y) : "1:" + std::to_string(y) + ":xtic(2)";
  }
};

AxisScale scale_of(const SweepAxis& axis) {
  AxisScale s;
  double lo, hi;
  s.numeric = all_numbers(axis.values, &lo, &hi);
  s.log = s.numeric && lo > 0 && hi / lo >= 8;
  return s;
}

// fps_vs_<field>: one data block per series (gnuplot `index`), one clause per series.
std::string plot_fps(const std::string& dir, const SweepSpec& spec, size_t a, const std::vector<FinishedPoint>& pts) {
  const SweepAxis& axis = spec.axes[a];
  const AxisScale scale = scale_of(axis);
  std::vector<std::string> series;
  std::map<std::string, std::vector<const FinishedPoint*>> by_series;
  for (const FinishedPoint& f : pts) {
    const std::string s = series_of(f.point, a);
    if (!by_series.count(s)) series.push_back(s);
    by_series[s].push_back(&f);
  }
  // a legend of more lines than this cannot be read: the first ones in sweep order, and the title says so
  constexpr size_t kMaxSeries = 12;
  const size_t all_series = series.size();
  if (series.size() > kMaxSeries) series.resize(kMaxSeries);
  const std::string stem = "fps_vs_" + file_stem(axis.field);
  std::string csv = "# x,value,fps,frame_ms,point (blocks: one per series)\n";
  std::string plot = "plot ";
  for (size_t i = 0; i < series.size(); ++i) {
    if (i) csv += "\n\n";
    csv += "# " + (series[i].empty() ? axis.field : series[i]) + "\n";
    for (const FinishedPoint* f : by_series[series[i]]) {
      const std::string& v = value_of(f->point, a);
      csv += scale.x_of(axis.values, v) + "," + csv_cell(v) + "," + format_number(f->report.totals().fps(), 6) + "," +
             format_number(frame_ms(f->report), 6) + "," + csv_cell(f->point.name) + "\n";
    }
    plot += std::string(i ? ", " : "") + (i ? "''" : gp_quote(stem + ".csv")) + " index " + std::to_string(i) +
            " using " + scale.using_col(3) + " with linespoints lw 2 pt 7 title " +
            gp_quote(series[i].empty() ? "replayed fps" : series[i]);
  }
  write_file_atomically((fs::path(dir) / (stem + ".csv")).string(), csv);
  const std::string gp = gnuplot_preamble(stem + ".png") + "set title " +
                         gp_quote("Frame rate against " + axis.field + " (" + spec.fidelity +
                                  (all_series > series.size() ? ", first " + std::to_string(series.size()) + " of " +
                                                                    std::to_string(all_series) + " combinations"
                                                              : std::string()) +
                                  ")") + "\nset xlabel " +
                         gp_quote(axis.field) + "\nset ylabel 'frame rate (frames/s)'\nset yrange [0:*]\n" +
                         scale.gnuplot(axis.values) + plot + "\n";
  run_gnuplot((fs::path(dir) / (stem + ".gp")).string(), gp, dir);
  return stem + ".png";
}

// stalls_vs_<field>: each cause's share of the cycles, at the other axes' first values.
std::string plot_stalls(const std::string& dir, const SweepSpec& spec, size_t a,
                        const std::vector<FinishedPoint>& pts) {
  const SweepAxis& axis = spec.axes[a];
  const AxisScale scale = scale_of(axis);
  std::string at_first;  // the series of the other axes' first values
  for (size_t b = 0; b < spec.axes.size(); ++b)
    if (b != a) at_first += (at_first.empty() ? "" : ", ") + spec.axes[b].field + "=" + spec.axes[b].values[0];
  const std::string stem = "stalls_vs_" + file_stem(axis.field);
  std::string csv = "x,value";
  for (const replay::StallCause& c : kStallCauses) csv += std::string(",") + c.name + "_pct";
  csv += "\n";
  for (const FinishedPoint& f : pts) {
    if (series_of(f.point, a) != at_first) continue;
    const std::string& v = value_of(f.point, a);
    csv += scale.x_of(axis.values, v) + "," + csv_cell(v);
    for (const replay::StallCause& c : kStallCauses) csv += "," + format_number(stall_pct(f.report, c), 6);
    csv += "\n";
  }
  write_file_atomically((fs::path(dir) / (stem + ".csv")).string(), csv);
  std::string plot = "plot ";
  for (size_t k = 0; k < kStallCauses.size(); ++k)
    plot += std::string(k ? ", " : "") + (k ? "''" : gp_quote(stem + ".csv")) + " skip 1 using " +
            scale.using_col(3 + int(k)) + " with linespoints lw 2 title " + gp_quote(kStallCauses[k].title);
  const std::string gp = gnuplot_preamble(stem + ".png") + "set title " +
                         gp_quote("Stall cycles by cause against " + axis.field +
                                  (at_first.empty() ? std::string() : " (" + at_first + ")")) +
                         "\nset xlabel " + gp_quote(axis.field) + "\nset ylabel 'stall cycles (% of cycles)'\n" +
                         "set yrange [0:*]\n" + scale.gnuplot(axis.values) + plot + "\n";
  run_gnuplot((fs::path(dir) / (stem + ".gp")).string(), gp, dir);
  return stem + ".png";
}

}  // namespace

std::string sweep_table_text(const SweepSpec& spec, const std::vector<FinishedPoint>& points, size_t max_rows) {
  TextTable t;
  for (const SweepAxis& a : spec.axes) t.header.push_back(a.field);
  for (const char* h : {"fps", "frame ms", "cycles"}) t.header.push_back(h);
  for (const replay::StallCause& c : kStallCauses) t.header.push_back(std::string(c.name) + " %");
  t.header.push_back("hazards");
  for (size_t i = 0; i < points.size() && i < max_rows; ++i) {
    const FinishedPoint& f = points[i];
    std::vector<std::string> row;
    for (const auto& [field, value] : f.point.assignments) row.push_back(value);
    const pb::FrameStats& s = f.report.totals();
    row.push_back(format_number(s.fps(), 5));
    row.push_back(format_number(frame_ms(f.report), 5));
    row.push_back(format_number(double(s.cycles())));
    for (const replay::StallCause& c : kStallCauses) row.push_back(format_number(stall_pct(f.report, c), 3));
    row.push_back(format_number(double(s.hazards())));
    t.rows.push_back(row);
  }
  std::string out = t.to_text();
  if (points.size() > max_rows)
    out += "... and " + std::to_string(points.size() - max_rows) + " more points (summary.csv has them all)\n";
  return out;
}

std::vector<std::string> plot_sweep_axes(const std::string& dir, const SweepSpec& spec,
                                         const std::vector<FinishedPoint>& points) {
  std::vector<std::string> pngs;
  if (points.empty()) return pngs;
  for (size_t a = 0; a < spec.axes.size(); ++a) {
    pngs.push_back(plot_fps(dir, spec, a, points));
    pngs.push_back(plot_stalls(dir, spec, a, points));
  }
  return pngs;
}

}  // namespace volmem::analysis
