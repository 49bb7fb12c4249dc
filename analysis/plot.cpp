#include "plot.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "format_util.h"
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

GnuplotRun run_gnuplot_in(const std::string& dir, const std::string& script, const std::string& define) {
  std::string cmd = dir.empty() ? "" : "cd " + shell_quote(dir) + " && ";
  cmd += "gnuplot " + (define.empty() ? "" : "-e " + shell_quote(define) + " ") + shell_quote(script) + " 2>&1";
  GnuplotRun run;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe) {
    char buf[512];
    while (fgets(buf, sizeof buf, pipe)) run.output += buf;
  }
  run.status = pipe ? pclose(pipe) : -1;
  return run;
}

void warn_gnuplot_missing(const std::string& script_path) {
  std::fprintf(stderr, "warning: gnuplot not found on PATH: skipping plot %s (install gnuplot-nox)\n",
               script_path.c_str());
}

void warn_gnuplot_failed(const std::string& script_path, const std::string& output) {
  std::fprintf(stderr, "warning: gnuplot failed on %s: %s\n", script_path.c_str(), output.c_str());
}

bool run_gnuplot(const std::string& script_path, const std::string& script, const std::string& workdir) {
  namespace fs = std::filesystem;
  write_file_atomically(script_path, script);
  if (!gnuplot_available()) {
    warn_gnuplot_missing(script_path);
    return false;
  }
  // The script names its PNG in "set output '...'" (gnuplot_preamble): gnuplot runs on a copy that renders
  // to a temporary name beside it, which is then installed by the output-path rules (output_file.h), so a
  // half-written PNG never appears under the final name and a symlink or FIFO there is respected. With a
  // workdir, gnuplot runs there and the script's relative names (the PNG, its data) are relative to it.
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
  const auto in_workdir = [&](const std::string& p) {
    return workdir.empty() || fs::path(p).is_absolute() ? p : (fs::path(workdir) / p).string();
  };
  const GnuplotRun run = run_gnuplot_in(workdir, workdir.empty() ? run_script : fs::absolute(run_script).string());
  if (run_script != script_path) ::unlink(run_script.c_str());
  if (run.status != 0) {
    if (!tmp.empty()) ::unlink(in_workdir(tmp).c_str());
    warn_gnuplot_failed(script_path, run.output);
    return false;
  }
  if (!tmp.empty()) install_output_file(in_workdir(tmp), in_workdir(png));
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
