// PNG plots through gnuplot (Debian gnuplot-nox), run as a subprocess on a script file written next
// to the CSV it reads. Without gnuplot, plots are skipped with a warning; nothing fails.
#pragma once
#include <string>

namespace volmem::analysis {

bool gnuplot_available();

// Writes `script` to script_path and runs gnuplot on it (in workdir when given: the script's relative
// names are then relative to it). The PNG the script names is rendered to a temporary name and
// installed through output_file.h (atomic, links and FIFOs respected). Returns false (and prints a
// warning to stderr) when gnuplot is missing or fails; the PNG named in the script is then absent.
bool run_gnuplot(const std::string& script_path, const std::string& script, const std::string& workdir = "");

// Runs gnuplot in `dir` on the script file `script` there (it names its files relative to dir), with
// `define` as a -e command before it when not empty. Returns gnuplot's exit status (-1: it could not
// be started) and what it printed.
struct GnuplotRun {
  int status = -1;
  std::string output;
};
GnuplotRun run_gnuplot_in(const std::string& dir, const std::string& script, const std::string& define = "");

// The warnings of a plot that was skipped: gnuplot missing, or failed with `output`.
void warn_gnuplot_missing(const std::string& script_path);
void warn_gnuplot_failed(const std::string& script_path, const std::string& output);

// Common preamble: PNG terminal of the given size, output file, grid, legend placement.
std::string gnuplot_preamble(const std::string& png_path, int width = 900, int height = 560);

}  // namespace volmem::analysis
