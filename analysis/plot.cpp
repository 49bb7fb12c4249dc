#include "plot.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "json_io.h"
#include "output_file.h"

namespace volmem::analysis {

bool gnuplot_available() {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::string p = path;
  for (size_t start = 0; start <= p.size();) {
    size_t end = p.find(':', start);
    if (end == std::string::npos) end = p.size();
    std::filesystem::path candidate = std::filesystem::path(p.substr(start, end - start)) / "gnuplot";
    if (access(candidate.c_str(), X_OK) == 0) return true;
    start = end + 1;
  }
  return false;
}

bool run_gnuplot(const std::string& script_path, const std::string& script) {
  write_file_atomically(script_path, script);
  if (!gnuplot_available()) {
    std::fprintf(stderr, "warning: gnuplot not found on PATH: skipping plot %s (install gnuplot-nox)\n",
                 script_path.c_str());
    return false;
  }
  // The script names its PNG in "set output '...'" (gnuplot_preamble): gnuplot runs on a copy that renders
  // to a temporary name beside it, which is then installed by the output-path rules (output_file.h), so a
  // half-written PNG never appears under the final name and a symlink or FIFO there is respected.
  std::string png, tmp, run_script = script_path;
  const std::string marker = "set output '";
  const size_t at = script.find(marker);
  if (at != std::string::npos) {
    const size_t begin = at + marker.size(), end = script.find('\'', begin);
    png = script.substr(begin, end - begin);
    tmp = png + ".tmp." + std::to_string(::getpid());
    run_script = script_path + ".run.tmp." + std::to_string(::getpid());
    std::string copy = script;
    copy.replace(begin, end - begin, tmp);
    write_file_atomically(run_script, copy);
  }
  std::string cmd = "gnuplot '" + run_script + "' 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string output;
  if (pipe) {
    char buf[512];
    while (fgets(buf, sizeof buf, pipe)) output += buf;
  }
  int status = pipe ? pclose(pipe) : -1;
  if (run_script != script_path) ::unlink(run_script.c_str());
  if (status != 0) {
    if (!tmp.empty()) ::unlink(tmp.c_str());
    std::fprintf(stderr, "warning: gnuplot failed on %s: %s\n", script_path.c_str(), output.c_str());
    return false;
  }
  if (!tmp.empty()) install_output_file(tmp, png);
  return true;
}

std::string gnuplot_preamble(const std::string& png_path, int width, int height) {
  return "set terminal pngcairo size " + std::to_string(width) + "," + std::to_string(height) +
         " enhanced font 'DejaVu Sans,10'\n"
         "set output '" + png_path + "'\n"
         "set datafile separator ','\n"
         "set grid\n"
         "set key outside right top box\n";
}

}  // namespace volmem::analysis
