// Output paths by kind (formats/output_file.h, DESIGN §5): regular and new files atomically, symlinks
// resolved (the link stays), character devices, FIFOs and sockets streamed, "-" to stdout, directories
// refused, a full disk reported with nothing left behind, a second concurrent writer refused. The same
// rules through the tools: replay --report (FIFO, symlink, device, -), tracegen export --out, analysis
// collect into a locked directory.
#include <fcntl.h>
#include <sched.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <cstring>
#include <functional>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "json_io.h"
#include "output_file.h"
#include "status.h"
#include "temp_dir.h"
#include "trace_io.h"
#include "volume.h"
#include "volume_write.h"

namespace fs = std::filesystem;
using namespace volmem;
using volmem::testing::read_all;
using volmem::testing::TempDir;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The category of the volmem::Error f throws (kInternal when it throws none: never expected).
ErrorKind kind_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.kind();
  }
  return ErrorKind::kInternal;
}

// Names in dir other than the expected ones (temporaries, lock files).
std::vector<std::string> leftovers(const fs::path& dir, const std::set<std::string>& expected) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (!expected.count(e.path().filename().string())) out.push_back(e.path().filename().string());
  return out;
}

// Reads a FIFO to its end in a thread.
struct FifoReader {
  std::string got;
  std::thread t;
  explicit FifoReader(const std::string& path) {
    t = std::thread([this, path] { got = read_all(path); });
  }
  std::string join() {
    t.join();
    return got;
  }
};

}  // namespace

TEST(OutputPaths, NewAndRegularFilesAreReplacedAtomicallyKeepingTheirMode) {
  TempDir d;
  const std::string p = d.file("out.json");
  write_output_file(p, "first, a longer version\n");
  EXPECT_EQ(read_all(p), "first, a longer version\n");
  ::chmod(p.c_str(), 0600);
  struct stat before;
  ASSERT_EQ(::stat(p.c_str(), &before), 0);
  write_output_file(p, "second\n");
  struct stat after;
  ASSERT_EQ(::stat(p.c_str(), &after), 0);
  EXPECT_EQ(read_all(p), "second\n");
  EXPECT_NE(before.st_ino, after.st_ino) << "replaced by rename, not rewritten in place";
  EXPECT_EQ(after.st_mode & 07777, 0600u) << "permission bits kept";
  EXPECT_TRUE(leftovers(d.path(), {"out.json"}).empty()) << "no temporary or lock file left";
}

TEST(OutputPaths, AnUncommittedFileLeavesNothing) {
  TempDir d;
  {
    OutputFile f(d.file("x.csv"));
    EXPECT_EQ(f.kind(), OutputKind::kFile);
    f.write("partial", 7);
    EXPECT_TRUE(fs::exists(f.temp_path()));
    EXPECT_FALSE(fs::exists(d.file("x.csv")));
  }
  EXPECT_TRUE(leftovers(d.path(), {}).empty());
}

TEST(OutputPaths, SymlinkTargetIsWrittenAndTheLinkStays) {
  TempDir d;
  fs::create_directories(d.path() / "real");
  write_output_file(d.file("real/target.json"), "old\n");
  fs::create_symlink("real/target.json", d.path() / "link.json");  // relative to the link's directory
  fs::create_symlink("link.json", d.path() / "link2.json");         // a chain
  write_output_file(d.file("link2.json"), "new\n");
  EXPECT_TRUE(fs::is_symlink(d.path() / "link.json"));
  EXPECT_TRUE(fs::is_symlink(d.path() / "link2.json"));
  EXPECT_EQ(read_all(d.file("real/target.json")), "new\n");
  EXPECT_TRUE(leftovers(d.path() / "real", {"target.json"}).empty());
  EXPECT_TRUE(leftovers(d.path(), {"real", "link.json", "link2.json"}).empty());
}

TEST(OutputPaths, DanglingSymlinkCreatesItsTarget) {
  TempDir d;
  fs::create_symlink("made.txt", d.path() / "dangling");
  write_output_file(d.file("dangling"), "created\n");
  EXPECT_TRUE(fs::is_symlink(d.path() / "dangling"));
  EXPECT_EQ(read_all(d.file("made.txt")), "created\n");
  fs::create_symlink("missing-dir/x", d.path() / "bad");
  EXPECT_TRUE(has(error_of([&] { write_output_file(d.file("bad"), "x"); }), "bad: cannot create"));
}

TEST(OutputPaths, FifoIsWrittenDirectlyToItsReader) {
  TempDir d;
  const std::string p = d.file("fifo");
  ASSERT_EQ(::mkfifo(p.c_str(), 0644), 0);
  FifoReader reader(p);
  write_output_file(p, "through the fifo\n");
  EXPECT_EQ(reader.join(), "through the fifo\n");
  struct stat st;
  ASSERT_EQ(::lstat(p.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "still a FIFO";
  EXPECT_TRUE(leftovers(d.path(), {"fifo"}).empty());
}

TEST(OutputPaths, TraceStreamsIntoAFifo) {
  TempDir d;
  const std::string fifo = d.file("trace.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  pb::TraceHeader h;
  h.mutable_volume()->set_dim_x(4);
  h.mutable_volume()->set_dim_y(4);
  h.mutable_volume()->set_dim_z(4);
  h.mutable_renderer()->set_subcube_edge(2);
  h.set_frame_count(0);
  FifoReader reader(fifo);
  {
    TraceWriter w(fifo, h);
    w.finish();
  }
  const std::string bytes = reader.join();
  const std::string copy = d.write("copy.trace", bytes);
  TraceReader r(copy);
  EXPECT_EQ(r.frame_count(), 0u);
  EXPECT_FALSE(r.index_recovered());
}

TEST(OutputPaths, CharacterDevicesAreWrittenDirectly) {
  TempDir d;
  // A private null and full device (mknod needs CAP_MKNOD): never the system's /dev/null.
  const std::string null = d.file("null"), full = d.file("full");
  if (::mknod(null.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0 || ::mknod(full.c_str(), S_IFCHR | 0666, makedev(1, 7)) != 0)
    GTEST_SKIP() << "cannot create device nodes here (mknod: " << std::strerror(errno) << "; needs CAP_MKNOD)";
  {
    OutputFile f(null);
    EXPECT_EQ(f.kind(), OutputKind::kStream);
    f.write("discarded", 9);
    f.commit();
  }
  fs::create_symlink("null", d.path() / "null-link");
  write_output_file(d.file("null-link"), "also discarded");
  std::string e = error_of([&] { write_output_file(full, std::string(1 << 16, 'x')); });
  EXPECT_TRUE(has(e, "full: write failed: No space left on device")) << e;
  EXPECT_EQ(kind_of([&] { write_output_file(full, std::string(1 << 16, 'x')); }), ErrorKind::kIo) << "exit 4, not 2";
  struct stat st;
  ASSERT_EQ(::lstat(null.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  ASSERT_EQ(::lstat(full.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode)) << "the device node is not replaced";
  EXPECT_TRUE(fs::is_symlink(d.path() / "null-link"));
  EXPECT_TRUE(leftovers(d.path(), {"null", "full", "null-link"}).empty());
}

TEST(OutputPaths, UnixSocketIsConnectedAndWritten) {
  TempDir d;
  const std::string p = d.file("sock");
  const int srv = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(srv, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, p.c_str(), sizeof a.sun_path - 1);
  ASSERT_EQ(::bind(srv, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(srv, 1), 0);
  std::string got;
  std::thread t([&] {
    const int c = ::accept(srv, nullptr, nullptr);
    char buf[256];
    for (ssize_t n; (n = ::read(c, buf, sizeof buf)) > 0;) got.append(buf, size_t(n));
    ::close(c);
  });
  write_output_file(p, "over the socket\n");
  t.join();
  ::close(srv);
  EXPECT_EQ(got, "over the socket\n");
  struct stat st;
  ASSERT_EQ(::lstat(p.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
}

TEST(OutputPaths, DirectoryIsRefused) {
  TempDir d;
  const std::string e = error_of([&] { write_output_file(d.path().string(), "x"); });
  EXPECT_EQ(e, d.path().string() + ": is a directory, not a file");
}

TEST(OutputPaths, DashAndALinkToStdoutWriteThroughTheDescriptor) {
  TempDir d;
  const std::string out = d.file("captured");
  fs::create_symlink("/proc/self/fd/1", d.path() / "to-stdout");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    try {
      if (!output_is_stdout("-") || !output_is_stdout(d.file("to-stdout"))) ::_exit(3);
      write_output_file("-", "one ");
      write_output_file(d.file("to-stdout"), "two\n");
    } catch (...) {
      ::_exit(4);
    }
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(read_all(out), "one two\n") << "both through fd 1, in order (the file was not replaced)";
  EXPECT_TRUE(fs::is_symlink(d.path() / "to-stdout"));
}

TEST(OutputPaths, FullDiskIsReportedAndLeavesNothing) {
  // A private mount namespace with a 64 KiB tmpfs, in a child process.
  TempDir d;
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (::unshare(CLONE_NEWNS) != 0 || ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
        ::mount("tmpfs", d.path().c_str(), "tmpfs", 0, "size=64k") != 0)
      ::_exit(77);
    const std::string p = d.file("big.bin");
    std::string e;
    ErrorKind kind = ErrorKind::kBadInput;
    try {
      write_output_file(p, std::string(1 << 20, 'x'));
    } catch (const Error& err) {
      e = err.what();
      kind = err.kind();
    }
    if (e != p + ": write failed: No space left on device") ::_exit(5);
    if (kind != ErrorKind::kIo) ::_exit(7);
    if (!leftovers(d.path(), {}).empty()) ::_exit(6);
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << "cannot mount a private tmpfs here (needs root / CAP_SYS_ADMIN)";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "5: wrong message, 6: something left behind, 7: not an I/O error";
}

TEST(OutputPaths, SecondWriterOfAFileIsRefused) {
  TempDir d;
  const std::string p = d.file("r.json");
  OutputFile first(p);
  first.write("a", 1);
  const std::string e = error_of([&] { OutputFile second(p); });
  EXPECT_TRUE(has(e, "r.json: another process (pid " + std::to_string(::getpid()))) << e;
  EXPECT_TRUE(has(e, "is writing this file; nothing was written")) << e;
  EXPECT_EQ(kind_of([&] { OutputFile second(p); }), ErrorKind::kIo) << "a busy output is an I/O condition (exit 4)";
  first.commit();
  EXPECT_EQ(read_all(p), "a");
  EXPECT_NO_THROW(write_output_file(p, "b"));  // free again
  EXPECT_TRUE(leftovers(d.path(), {"r.json"}).empty());
}

// status.h's categories: a path the user got wrong is bad input (exit 2), a system that fails a valid
// request is an I/O failure (exit 4).
TEST(OutputPaths, ErrorsAreCategorisedBadInputOrIo) {
  TempDir d;
  fs::create_directory(d.path() / "adir");
  EXPECT_EQ(kind_of([&] { write_output_file(d.file("adir"), "x"); }), ErrorKind::kBadInput);
  EXPECT_EQ(kind_of([&] { write_output_file(d.file("no/such/dir/r.json"), "x"); }), ErrorKind::kBadInput);
  EXPECT_EQ(kind_of([&] { (void)open_volume("file:" + d.file("missing.nii")); }), ErrorKind::kBadInput);
  EXPECT_EQ(kind_of([&] { (void)open_volume("file:" + d.file("adir") + ",format=nifti"); }), ErrorKind::kBadInput);
  EXPECT_EQ(kind_of([&] { (void)open_volume("marschner-lobb:size=0"); }), ErrorKind::kBadInput);
  EXPECT_EQ(errno_kind(ENOENT), ErrorKind::kBadInput);
  EXPECT_EQ(errno_kind(EACCES), ErrorKind::kBadInput);
  for (int err : {EIO, ENOSPC, EDQUOT, EFBIG, EROFS, EWOULDBLOCK})
    EXPECT_EQ(errno_kind(err), ErrorKind::kIo) << std::strerror(err);
  EXPECT_EQ(exit_status(ErrorKind::kBadInput), 2);
  EXPECT_EQ(exit_status(ErrorKind::kIo), 4);
  EXPECT_EQ(exit_status(ErrorKind::kInternal), 3);
  const Error e = sys_error("f", "byte 3", "read failed", EIO);
  EXPECT_EQ(std::string(e.what()), "f: byte 3: read failed: Input/output error");
  EXPECT_EQ(e.kind(), ErrorKind::kIo);
}

TEST(OutputPaths, LeftoverLockFileOfAKilledWriterIsReused) {
  TempDir d;
  d.write("r.json.lock", "12345 replay\n");  // what a SIGKILLed writer leaves
  write_output_file(d.file("r.json"), "ok");
  EXPECT_EQ(read_all(d.file("r.json")), "ok");
  EXPECT_TRUE(leftovers(d.path(), {"r.json"}).empty());
}

TEST(OutputPaths, SecondWriterIntoADirectoryIsRefused) {
  TempDir d;
  const std::string dir = d.file("sweep");
  DirectoryLock first(dir);
  const std::string e = error_of([&] { DirectoryLock second(dir); });
  EXPECT_TRUE(has(e, "sweep: another process (pid " + std::to_string(::getpid()))) << e;
  EXPECT_EQ(kind_of([&] { DirectoryLock second(dir); }), ErrorKind::kIo);
  EXPECT_TRUE(leftovers(dir, {}).empty()) << "the lock creates nothing in the directory";
}

TEST(OutputPaths, VolumeWritersFollowTheRules) {
  TempDir d;
  const uint32_t dims[3] = {2, 2, 2};
  const uint16_t data[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  fs::create_symlink("vol.raw", d.path() / "link.raw");
  write_raw_volume(d.file("link.raw"), dims, VoxelType::kUint16, data);
  EXPECT_TRUE(fs::is_symlink(d.path() / "link.raw"));
  EXPECT_EQ(read_all(d.file("vol.raw")).size(), 16u);
}

// --- content hash (VolumeRef.content_hash) ---

TEST(VolumeHash, FileHashFollowsTheVoxelsAndProceduralTheSpec) {
  TempDir d;
  const uint32_t dims[3] = {3, 4, 5};
  std::vector<uint16_t> v(60);
  for (size_t i = 0; i < v.size(); ++i) v[i] = uint16_t(i * 1000);
  write_raw_volume(d.file("a.raw"), dims, VoxelType::kUint16, v.data());
  const std::string spec = "file:" + d.file("a.raw") + ",dims=3x4x5,type=uint16";
  const uint64_t h1 = volume_content_hash(*open_volume(spec));
  EXPECT_NE(h1, 0u);
  EXPECT_EQ(h1, volume_content_hash(*open_volume(spec))) << "deterministic";
  v[17] ^= 1;
  write_raw_volume(d.file("a.raw"), dims, VoxelType::kUint16, v.data());
  EXPECT_NE(h1, volume_content_hash(*open_volume(spec))) << "one changed voxel changes the hash";
  const uint64_t p1 = volume_content_hash(*open_volume("shepp-logan:size=16"));
  EXPECT_EQ(p1, volume_content_hash(*open_volume("shepp-logan:size=16")));
  EXPECT_NE(p1, volume_content_hash(*open_volume("shepp-logan:size=17")));
  EXPECT_NE(p1, volume_content_hash(*open_volume("marschner-lobb:size=16")));
}
