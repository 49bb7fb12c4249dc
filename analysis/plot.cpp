#include "plot.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "json_io.h"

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
  std::string cmd = "gnuplot '" + script_path + "' 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string output;
  if (pipe) {
    char buf[512];
    while (fgets(buf, sizeof buf, pipe)) output += buf;
  }
  int status = pipe ? pclose(pipe) : -1;
  if (status != 0) {
    std::fprintf(stderr, "warning: gnuplot failed on %s: %s\n", script_path.c_str(), output.c_str());
    return false;
  }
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
