// Error reporting shared by all volmem libraries. Libraries never exit(); they throw volmem::Error,
// which carries the file, the place inside it and the problem. CLIs catch it at main() and print
// one line "error: <file>: <place>: <problem>", then exit with status 2.
#pragma once
#include <stdexcept>
#include <string>

namespace volmem {

class Error : public std::runtime_error {
 public:
  // file: the input the problem is in (may be empty); place: "chunk 3 (frame 1)", "line 4",
  // "field cache.banks"... (may be empty); problem: what is wrong, in words a user understands.
  Error(std::string file, std::string place, std::string problem)
      : std::runtime_error(format(file, place, problem)),
        file_(std::move(file)), place_(std::move(place)), problem_(std::move(problem)) {}

  const std::string& file() const { return file_; }
  const std::string& place() const { return place_; }
  const std::string& problem() const { return problem_; }

  static std::string format(const std::string& file, const std::string& place, const std::string& problem) {
    std::string s;
    if (!file.empty()) s += file + ": ";
    if (!place.empty()) s += place + ": ";
    return s + problem;
  }

 private:
  std::string file_, place_, problem_;
};

// Exit status for bad input (files, configs, flags), as every volmem CLI promises.
inline constexpr int kExitBadInput = 2;

}  // namespace volmem
