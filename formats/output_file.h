// Output paths (DESIGN §5), one rule for every file a volmem tool writes (traces, reports, exports,
// images, CSV, JSON, Markdown, sweep files):
//   - a regular file or a new path: written to "<path>.tmp.<pid>[.<n>]" and renamed over it when complete
//     (the old file's permission bits are kept); a failed or interrupted write leaves nothing new behind;
//   - a symlink: resolved (the whole chain, relative links against their directory) and its target written
//     by these same rules; the link itself stays. A dangling link's final target is created (atomically),
//     like a shell redirection would;
//   - a character device (/dev/null, /dev/full, a tty), a FIFO or a UNIX socket: opened and written
//     directly, streaming, with no temporary file (a FIFO blocks until a reader opens it);
//   - "-", or a symlink whose target is this process's standard output or error (/dev/stdout with stdout
//     redirected to a file or a pipe): written through that descriptor;
//   - a directory or a block device: refused ("is a directory, not a file").
// Concurrent writers: a regular output is locked while it is written (flock on "<target>.lock", removed
// when the write ends; only a killed writer leaves it behind, and the next writer reuses it). A second
// writer of the same output fails at once with "another process (pid P, NAME) is writing this file".
// Directories that a command fills as a whole (sweep, report, profile, sram outputs) are locked with
// DirectoryLock (flock on the directory itself: nothing is created in it).
// Every problem throws volmem::Error(<path as given>, "", <problem>).
#pragma once
#include <cstddef>
#include <string>

namespace volmem {

enum class OutputKind {
  kFile,    // regular file or new path: temporary + rename
  kStream,  // character device, FIFO, socket: written directly
  kStdout,  // "-" or a link to this process's stdout/stderr: written through the descriptor
};

class OutputFile {
 public:
  // durable: fsync the file (and the directory after the rename) before commit() returns.
  explicit OutputFile(const std::string& path, bool durable = false);
  ~OutputFile();  // an uncommitted regular output: the temporary file is removed
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  void write(const void* data, size_t bytes);  // unbuffered: callers buffer
  void commit();                               // regular: close + rename; stream: close; stdout: nothing

  OutputKind kind() const { return kind_; }
  const std::string& path() const { return path_; }      // as given (error messages)
  const std::string& target() const { return target_; }  // the file the bytes end up in
  const std::string& temp_path() const { return tmp_; }  // empty unless kFile

 private:
  std::string path_, target_, tmp_, lock_path_;
  int fd_ = -1, lock_fd_ = -1;
  OutputKind kind_ = OutputKind::kFile;
  bool durable_ = false, committed_ = false, created_ = false;
  void release_lock();
};

// Writes bytes to path by the rules above (json_io.h's write_file_atomically calls this).
void write_output_file(const std::string& path, const std::string& bytes, bool durable = false);

// True for "-" and for a path that names this process's standard output (its table then goes to stderr).
bool output_is_stdout(const std::string& path);

// Moves a finished temporary file (written by a subprocess such as gnuplot, in the same directory as
// path) to path by the rules above: renamed over a regular file or a link's target, copied into a
// stream. The temporary file is gone afterwards either way.
void install_output_file(const std::string& tmp_path, const std::string& path);

// Output directories (docs/output-paths.md): every directory an output flag names (--png-dir,
// --image-dir, --out DIR) is created with its missing parents, like mkdir -p; an output file's directory
// must exist (as for a shell redirection). An existing non-directory is refused (Error(dir, "", "is a file, not a directory")), a
// failed mkdir throws sys_error (bad input for EACCES/ENOTDIR..., I/O otherwise).
void create_output_directory(const std::string& dir);

// Exclusive, non-blocking lock of a directory a command fills (flock on the directory; created if
// missing, with its parents: create_output_directory). A second holder fails with Error(dir, "", "another process (pid P, NAME) is writing into
// this directory ..."). Released by the destructor.
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::string& dir);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace volmem
