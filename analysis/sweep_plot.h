// What `analysis sweep` and `collect` show besides summary.csv/json: a table of the finished points
// (printed) and, per varied field, PNG plots of the frame rate and of the stall causes against that
// field's values (gnuplot, written into the sweep directory with relative names).
#pragma once
#include <string>
#include <vector>

#include "report.pb.h"
#include "sweep.h"

namespace volmem::analysis {

// One row per point: the varied fields' values, fps, frame time (ms), cycles, each stall cause as a
// share of the cycles (%), hazards. At most `max_rows` rows, then one line saying how many more.
std::string sweep_table_text(const SweepSpec& spec, const std::vector<FinishedPoint>& points, size_t max_rows);

// For each axis A: DIR/fps_vs_<A>.{csv,gp,png}, one line per combination of the other axes' values,
// and DIR/stalls_vs_<A>.{csv,gp,png}, each stall cause's share of the cycles, at the other axes' first
// values. A field whose values are all numbers is plotted on a numeric axis (log 2 when they span a
// factor of 8 or more), any other field by its values in sweep order. Returns the PNGs asked for
// (gnuplot missing or failing: a warning, the PNG absent).
std::vector<std::string> plot_sweep_axes(const std::string& dir, const SweepSpec& spec,
                                         const std::vector<FinishedPoint>& points);

}  // namespace volmem::analysis
