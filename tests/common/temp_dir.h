// Temporary directories for the tests (every test binary: tests/CMakeLists.txt puts tests/common on the
// include path). One helper instead of one per suite.
//
//   TempDir d;                       // fresh /tmp/volmem-<test binary>-XXXXXX, removed with d
//   TempDir d(TempDir::kPreferRam);  // on /dev/shm when writable (tests that rewrite files thousands of times)
//   d.file("x.trace"), d.write("x.bin", bytes), d.path(), d.str()
//   read_all(path), write_text(path, text)
//   process_temp_dir()               // one directory for the whole test process (suite fixtures, traces
//                                    // cached across tests), removed when the process exits
#pragma once
#include <errno.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <system_error>

namespace volmem::testing {

class TempDir {
 public:
  enum Place { kTmp, kPreferRam };

  explicit TempDir(Place place = kTmp) : owner_(::getpid()) {
    // tmpfs when asked for and there is one: ext4 flushes a truncated-and-rewritten file on close
    // (auto_da_alloc), which costs milliseconds each.
    const bool ram = place == kPreferRam && std::filesystem::is_directory("/dev/shm") && ::access("/dev/shm", W_OK) == 0;
    const std::filesystem::path base = ram ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
    std::string pattern = (base / (std::string("volmem-") + program_invocation_short_name + "-XXXXXX")).string();
    if (!::mkdtemp(pattern.data())) throw std::system_error(errno, std::generic_category(), "mkdtemp " + pattern);
    path_ = pattern;
  }
  ~TempDir() {
    if (::getpid() != owner_) return;  // a forked child that exits normally leaves its parent's directory alone
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }
  // The path of `name` inside the directory (not created).
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  // Writes `bytes` to `name` inside the directory; returns its path.
  std::string write(const std::string& name, const std::string& bytes) const {
    std::ofstream f(file(name), std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!f) throw std::runtime_error("cannot write " + file(name));
    return file(name);
  }

 private:
  std::filesystem::path path_;
  pid_t owner_;
};

// The whole content of a file ("" when it cannot be read).
inline std::string read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

inline void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// One directory for the whole test process, made on first use, removed at exit.
inline const std::filesystem::path& process_temp_dir() {
  static const TempDir dir;
  return dir.path();
}

}  // namespace volmem::testing
