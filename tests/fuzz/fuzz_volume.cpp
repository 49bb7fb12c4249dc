// Fuzzes the volume file readers (volume_files.cpp) through open_volume, then reads every voxel back
// (volume_content_hash streams read_box over the whole volume). One source, four targets: the
// compile definition VOLMEM_FUZZ_VOLUME picks the reader (raw, nrrd, nifti, den). The readers choose the
// format by extension and niftilib/teem open by name, so each input is written to a real file with
// the right extension in a private temporary directory (not a memfd):
//   raw    the input's first line is the spec's key list (e.g. "dims=4x4x4,type=uint16,endian=big"),
//          the rest is the file (so the raw spec keys are fuzzed too)
//   nrrd   the file, as in.nrrd (attached header; a "data file:" line may name a detached file)
//   nifti  the file, as in.nii, or in.nii.gz when it starts with the gzip magic
//   den    the file, as in.den
#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "status.h"
#include "volume.h"

#ifndef VOLMEM_FUZZ_VOLUME
#error "VOLMEM_FUZZ_VOLUME must name the reader: raw, nrrd, nifti or den"
#endif
#define VOLMEM_FUZZ_STR2(x) #x
#define VOLMEM_FUZZ_STR(x) VOLMEM_FUZZ_STR2(x)

namespace {

const std::string& temp_dir() {
  static const std::string dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::string t = std::string(base && *base ? base : "/tmp") + "/volmem-fuzz-volume-XXXXXX";
    if (!::mkdtemp(t.data())) std::abort();
    static std::string at_exit = t;
    std::atexit([] { ::rmdir(at_exit.c_str()); });
    return t;
  }();
  return dir;
}

void write_file(const std::string& path, const uint8_t* data, size_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) std::abort();
  for (size_t done = 0; done < size;) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n <= 0) std::abort();
    done += size_t(n);
  }
  ::close(fd);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string format = VOLMEM_FUZZ_STR(VOLMEM_FUZZ_VOLUME);
  std::string spec;
  std::string path;
  if (format == "raw") {
    const auto* nl = static_cast<const uint8_t*>(std::memchr(data, '\n', size));
    if (!nl) return 0;
    const std::string keys(reinterpret_cast<const char*>(data), size_t(nl - data));
    path = temp_dir() + "/in.raw";
    write_file(path, nl + 1, size - size_t(nl + 1 - data));
    spec = "file:" + path + (keys.empty() ? "" : "," + keys);
  } else {
    const bool gz = format == "nifti" && size >= 2 && data[0] == 0x1f && data[1] == 0x8b;
    path = temp_dir() + "/in." + (format == "nifti" ? std::string(gz ? "nii.gz" : "nii") : format);
    write_file(path, data, size);
    spec = "file:" + path;
  }
  try {
    const auto v = volmem::open_volume(spec);
    const volmem::VolumeInfo& info = v->info();
    if (info.dims[0] == 0 || info.dims[1] == 0 || info.dims[2] == 0) std::abort();  // readers promise 1..65535
    (void)volmem::volume_content_hash(*v);
  } catch (const volmem::Error&) {
  }
  ::unlink(path.c_str());
  return 0;
}
