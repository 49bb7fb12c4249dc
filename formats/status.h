// Error reporting shared by all volmem libraries. Libraries never exit(); they throw volmem::Error,
// which carries the file, the place inside it, the problem and a category. CLIs catch it at main()
// (cli_main.h) and print one line "error: <file>: <place>: <problem>", then exit with the category's
// status (README, "Exit status"):
//   0 success; 1 a check failed (analysis compare: a regression);
//   2 bad input: a file, config, spec or flag is wrong (also a missing or unreadable input path);
//   3 internal error: a volmem bug or out of memory ("internal error: ..." / "error: out of memory");
//   4 I/O failure: the system failed a read or write of a valid request (disk full, EIO, a read-only
//     file system, an output locked by another volmem process).
// Field convention: file = the file (or spec) the problem is in, empty when none; place = where in it
// ("chunk 3 (frame 1)", "line 4", "field cache.banks") or, for a command-line flag, the flag and its
// value ("--frames 3:1"); problem = what is wrong, in words a user understands.
#pragma once
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace volmem {

enum class ErrorKind { kBadInput, kIo, kInternal };

class Error : public std::runtime_error {
 public:
  Error(std::string file, std::string place, std::string problem, ErrorKind kind = ErrorKind::kBadInput)
      : std::runtime_error(format(file, place, problem)),
        file_(std::move(file)), place_(std::move(place)), problem_(std::move(problem)), kind_(kind) {}

  const std::string& file() const { return file_; }
  const std::string& place() const { return place_; }
  const std::string& problem() const { return problem_; }
  ErrorKind kind() const { return kind_; }

  static std::string format(const std::string& file, const std::string& place, const std::string& problem) {
    std::string s;
    if (!file.empty()) s += file + ": ";
    if (!place.empty()) s += place + ": ";
    return s + problem;
  }

 private:
  std::string file_, place_, problem_;
  ErrorKind kind_;
};

// The category of a failed system call: a path the user named that does not exist, is not
// accessible or is the wrong kind of file is bad input; everything else (EIO, ENOSPC, EDQUOT, EFBIG,
// EROFS, EBUSY, EAGAIN, ...) is an I/O failure.
inline ErrorKind errno_kind(int err) {
  switch (err) {
    case ENOENT: case ENOTDIR: case EISDIR: case EACCES: case EPERM: case ENAMETOOLONG: case ELOOP:
    case ENXIO: case ENODEV: case EEXIST: case EINVAL:
      return ErrorKind::kBadInput;
    default:
      return ErrorKind::kIo;
  }
}

// Error for a failed system call: problem "<what>: <strerror(err)>", category from errno_kind.
inline Error sys_error(std::string file, std::string place, const std::string& what, int err) {
  return Error(std::move(file), std::move(place), what + ": " + std::strerror(err), errno_kind(err));
}

// Exit statuses (README, "Exit status").
inline constexpr int kExitCheckFailed = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitInternal = 3;
inline constexpr int kExitIo = 4;

inline int exit_status(ErrorKind k) {
  switch (k) {
    case ErrorKind::kBadInput: return kExitBadInput;
    case ErrorKind::kIo: return kExitIo;
    case ErrorKind::kInternal: return kExitInternal;
  }
  return kExitInternal;
}

}  // namespace volmem
