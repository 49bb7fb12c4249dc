// Output paths by kind (output_file.h): regular files atomically, links resolved, devices, FIFOs and
// sockets streamed, "-" to stdout; locks against a second writer.
#include "output_file.h"

#include <fcntl.h>
#include <limits.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "status.h"

namespace volmem {

namespace {

// A failed system call on `file`: "<what>: <strerror(errno)>", categorised by errno (status.h).
Error sys_err(const std::string& file, const std::string& what) { return sys_error(file, "", what, errno); }

std::string dir_of(const std::string& p) {
  const size_t slash = p.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : p.substr(0, slash);
}

std::string self_name() {
  std::ifstream in("/proc/self/comm");
  std::string s;
  std::getline(in, s);
  return s;
}

// The pid of the process holding a flock on (dev, ino), from /proc/locks ("1: FLOCK  ADVISORY  WRITE
// 1234 08:01:5678 0 EOF"), and its name; empty if unknown.
std::string lock_holder(dev_t dev, ino_t ino) {
  std::ifstream in("/proc/locks");
  std::string line;
  char want[64];
  std::snprintf(want, sizeof want, "%02x:%02x:%llu", major(dev), minor(dev), (unsigned long long)ino);
  while (std::getline(in, line)) {
    if (line.find("FLOCK") == std::string::npos || line.find(want) == std::string::npos) continue;
    char kind[16], adv[16], mode[16];
    long pid = 0;
    if (std::sscanf(line.c_str(), "%*[^:]: %15s %15s %15s %ld", kind, adv, mode, &pid) != 4 || pid <= 0) continue;
    std::ifstream comm("/proc/" + std::to_string(pid) + "/comm");
    std::string name;
    std::getline(comm, name);
    return "pid " + std::to_string(pid) + (name.empty() ? "" : ", " + name);
  }
  return "";
}

struct Resolved {
  OutputKind kind = OutputKind::kFile;
  std::string target;
  int std_fd = -1;  // kStdout: the descriptor
};

// The final path a dangling symlink chain points at (it does not exist).
std::string follow_dangling(const std::string& path) {
  std::string cur = path;
  for (int hops = 0; hops < 40; ++hops) {
    char buf[PATH_MAX];
    const ssize_t n = ::readlink(cur.c_str(), buf, sizeof buf - 1);
    if (n < 0) throw sys_err(path, "cannot read the symbolic link " + cur);
    std::string t(buf, size_t(n));
    std::string next = !t.empty() && t[0] == '/' ? t : dir_of(cur) + "/" + t;
    struct stat ls;
    if (::lstat(next.c_str(), &ls) != 0) {
      if (errno == ENOENT) return next;
      throw sys_err(path, "cannot examine the link target " + next);
    }
    if (!S_ISLNK(ls.st_mode)) return next;
    cur = next;
  }
  throw Error(path, "", "too many levels of symbolic links");
}

bool same_file_as_fd(const struct stat& st, int fd) {
  struct stat fs;
  return ::fstat(fd, &fs) == 0 && fs.st_dev == st.st_dev && fs.st_ino == st.st_ino;
}

Resolved resolve(const std::string& path) {
  Resolved r;
  if (path == "-") {
    r.kind = OutputKind::kStdout;
    r.target = "-";
    r.std_fd = STDOUT_FILENO;
    return r;
  }
  if (path.empty()) throw Error("", "", "empty output path");
  r.target = path;
  struct stat st;
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return r;  // a new regular file
    throw sys_err(path, "cannot examine the output path");
  }
  if (S_ISLNK(st.st_mode)) {
    if (::stat(path.c_str(), &st) != 0) {
      if (errno != ENOENT) throw sys_err(path, "cannot follow the symbolic link");
      r.target = follow_dangling(path);  // dangling: create its final target
      return r;
    }
    for (int fd : {STDOUT_FILENO, STDERR_FILENO})
      if (same_file_as_fd(st, fd)) {
        r.kind = OutputKind::kStdout;
        r.std_fd = fd;
        return r;
      }
    if (S_ISREG(st.st_mode)) {
      char* real = ::realpath(path.c_str(), nullptr);
      if (!real) throw sys_err(path, "cannot resolve the symbolic link");
      r.target = real;
      std::free(real);
    }
  }
  if (S_ISREG(st.st_mode)) return r;
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || S_ISSOCK(st.st_mode)) {
    r.kind = OutputKind::kStream;
    return r;
  }
  if (S_ISDIR(st.st_mode)) throw Error(path, "", "is a directory, not a file");
  if (S_ISBLK(st.st_mode))
    throw Error(path, "", "is a block device (volmem writes regular files, character devices, FIFOs and sockets)");
  throw Error(path, "", "is neither a regular file, a character device, a FIFO nor a socket");
}

int open_stream(const std::string& path) {
  int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
  if (fd >= 0 || errno != ENXIO) {
    if (fd < 0) throw sys_err(path, "cannot open for writing");
    return fd;
  }
  // A UNIX socket cannot be open()ed: connect to it.
  struct sockaddr_un addr;
  std::memset(&addr, 0, sizeof addr);
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) throw Error(path, "", "socket path too long to connect to");
  std::memcpy(addr.sun_path, path.c_str(), path.size());
  fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw sys_err(path, "cannot create a socket");
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int err = errno;
    ::close(fd);
    errno = err;
    throw sys_err(path, "cannot connect to the socket");
  }
  return fd;
}

// Exclusive lock of a regular output: flock on lock_path, which the holder removes before it unlocks
// (unlock_output), so a lock file that exists and can be locked is a leftover or a race: check that the
// locked file is still the one under the name. Returns the descriptor.
int lock_output(const std::string& path, const std::string& lock_path) {
  int fd = -1;
  for (int attempt = 0;; ++attempt) {
    fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw sys_err(path, "cannot create the lock file " + lock_path);
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      struct stat st;
      std::string who;
      if (::fstat(fd, &st) == 0) who = lock_holder(st.st_dev, st.st_ino);
      ::close(fd);
      fd = -1;
      if (err != EWOULDBLOCK) {
        errno = err;
        throw sys_err(path, "cannot lock " + lock_path);
      }
      throw Error(path, "", "another process" + (who.empty() ? "" : " (" + who + ")") +
                                 " is writing this file; nothing was written (lock " + lock_path + ")",
                  ErrorKind::kIo);
    }
    struct stat a, b;
    if (::fstat(fd, &a) == 0 && ::stat(lock_path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
        a.st_ino == b.st_ino)
      break;
    ::close(fd);
    fd = -1;
    if (attempt > 100) throw Error(path, "", "cannot lock " + lock_path + " (it keeps being replaced)", ErrorKind::kIo);
  }
  const std::string me = std::to_string(::getpid()) + " " + self_name() + "\n";
  if (::ftruncate(fd, 0) == 0 && ::write(fd, me.data(), me.size()) < 0) {
    // the content is only informative
  }
  return fd;
}

void unlock_output(int fd, const std::string& lock_path) {
  if (fd < 0) return;
  ::unlink(lock_path.c_str());  // while still holding it (see lock_output)
  ::close(fd);
}

}  // namespace

OutputFile::OutputFile(const std::string& path, bool durable) : path_(path), durable_(durable) {
  const Resolved r = resolve(path);
  kind_ = r.kind;
  target_ = r.target;
  if (kind_ == OutputKind::kStdout) {
    std::fflush(r.std_fd == STDOUT_FILENO ? stdout : stderr);
    fd_ = r.std_fd;
    return;
  }
  if (kind_ == OutputKind::kStream) {
    fd_ = open_stream(target_);
    struct stat st;
    // Two writers into one FIFO would interleave: lock it (devices such as /dev/null are shared freely).
    if (::fstat(fd_, &st) == 0 && S_ISFIFO(st.st_mode) && ::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const std::string who = lock_holder(st.st_dev, st.st_ino);
      ::close(fd_);
      fd_ = -1;
      throw Error(path_, "", "another process" + (who.empty() ? "" : " (" + who + ")") +
                                 " is writing into this FIFO; nothing was written",
                  ErrorKind::kIo);
    }
    return;
  }
  lock_path_ = target_ + ".lock";
  lock_fd_ = lock_output(path_, lock_path_);
  tmp_ = target_ + ".tmp." + std::to_string(::getpid());
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int err = errno;
    release_lock();
    errno = err;
    throw sys_err(path_, "cannot create " + tmp_);
  }
  created_ = true;
  struct stat old;
  if (::stat(target_.c_str(), &old) == 0 && S_ISREG(old.st_mode)) ::fchmod(fd_, old.st_mode & 07777);
}

void OutputFile::release_lock() {
  unlock_output(lock_fd_, lock_path_);
  lock_fd_ = -1;
}

OutputFile::~OutputFile() {
  if (kind_ != OutputKind::kStdout && fd_ >= 0) ::close(fd_);
  if (created_ && !committed_) ::unlink(tmp_.c_str());
  release_lock();
}

void OutputFile::write(const void* data, size_t bytes) {
  if (fd_ < 0 || committed_) throw Error(path_, "", "write after commit");
  const char* p = static_cast<const char*>(data);
  while (bytes) {
    const ssize_t n = ::write(fd_, p, bytes);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      throw sys_err(kind_ == OutputKind::kStdout && path_ == "-" ? "<stdout>" : path_, "write failed");
    }
    p += n;
    bytes -= size_t(n);
  }
}

void OutputFile::commit() {
  if (committed_) return;
  if (kind_ == OutputKind::kStdout) {
    committed_ = true;
    return;
  }
  const int fd = fd_;
  fd_ = -1;
  if (kind_ == OutputKind::kStream) {
    committed_ = true;
    if (::close(fd) != 0) throw sys_err(path_, "write failed");
    return;
  }
  if (durable_ && ::fsync(fd) != 0) {
    ::close(fd);
    throw sys_err(path_, "cannot sync " + tmp_);
  }
  if (::close(fd) != 0) throw sys_err(path_, "write failed");
  if (::rename(tmp_.c_str(), target_.c_str()) != 0)
    throw sys_err(path_, "cannot rename the temporary file into place");
  committed_ = true;
  if (durable_) {
    const int dfd = ::open(dir_of(target_).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
      ::fsync(dfd);
      ::close(dfd);
    }
  }
  release_lock();
}

void write_output_file(const std::string& path, const std::string& bytes, bool durable) {
  OutputFile out(path, durable);
  out.write(bytes.data(), bytes.size());
  out.commit();
}

bool output_is_stdout(const std::string& path) {
  if (path == "-") return true;
  struct stat st;
  return !path.empty() && ::stat(path.c_str(), &st) == 0 && same_file_as_fd(st, STDOUT_FILENO);
}

void install_output_file(const std::string& tmp_path, const std::string& path) {
  struct Remove {
    const std::string& p;
    ~Remove() { ::unlink(p.c_str()); }
  } remove{tmp_path};
  const Resolved r = resolve(path);
  if (r.kind == OutputKind::kFile) {
    const std::string lock_path = r.target + ".lock";
    const int lock = lock_output(path, lock_path);
    const int rc = ::rename(tmp_path.c_str(), r.target.c_str());
    const int err = errno;
    unlock_output(lock, lock_path);
    errno = err;
    if (rc != 0) throw sys_err(path, "cannot rename the temporary file into place");
    return;
  }
  std::ifstream in(tmp_path, std::ios::binary);
  if (!in) throw sys_err(path, "cannot read " + tmp_path);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  write_output_file(path, bytes);
}

void create_output_directory(const std::string& dir) {
  if (dir.empty()) return;
  struct stat st;
  if (::stat(dir.c_str(), &st) == 0) {
    if (!S_ISDIR(st.st_mode)) throw Error(dir, "", "is a file, not a directory (an output directory is needed here)");
    return;
  }
  const size_t slash = dir.find_last_of('/', dir.find_last_not_of('/'));
  if (slash != std::string::npos && slash > 0) create_output_directory(dir.substr(0, slash));
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) throw sys_err(dir, "cannot create the output directory");
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw Error(dir, "", "is a file, not a directory (an output directory is needed here)");
}

DirectoryLock::DirectoryLock(const std::string& dir) {
  create_output_directory(dir);
  fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd_ < 0) throw sys_err(dir, "cannot open the output directory");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    struct stat st;
    std::string who;
    if (::fstat(fd_, &st) == 0) who = lock_holder(st.st_dev, st.st_ino);
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK) {
      errno = err;
      throw sys_err(dir, "cannot lock the output directory");
    }
    throw Error(dir, "", "another process" + (who.empty() ? "" : " (" + who + ")") +
                             " is writing into this directory; wait for it to finish or choose another --out",
                 ErrorKind::kIo);
  }
}

DirectoryLock::~DirectoryLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace volmem
