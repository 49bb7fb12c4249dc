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

// Common preamble: PNG terminal of the given size, output file, grid, legend placement.
std::string gnuplot_preamble(const std::string& png_path, int width = 900, int height = 560);

}  // namespace volmem::analysis
