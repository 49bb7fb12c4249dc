// Plain (non-libFuzzer) driver for the fuzz targets: runs each named target's LLVMFuzzerTestOneInput
// over files and directories (every regular file under a directory, in path order), as a normal test in
// every build, the sanitizer build included. A crash, an escaping exception or a sanitizer report fails
// it; so does a target that got no input at all (a missing corpus must not pass silently).
//   fuzz_regress TARGET PATH... -- [TARGET PATH... --]...
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#define VOLMEM_FUZZ_TARGETS(X) \
  X(trace_reader) X(json_report) X(text_config) X(png) X(volume_raw) X(volume_nrrd) X(volume_nifti) X(volume_den)

#define VOLMEM_FUZZ_DECLARE(t) extern "C" int volmem_fuzz_##t(const uint8_t* data, size_t size);
VOLMEM_FUZZ_TARGETS(VOLMEM_FUZZ_DECLARE)

namespace {

struct Target {
  const char* name;
  int (*run)(const uint8_t*, size_t);
};
#define VOLMEM_FUZZ_ROW(t) {#t, volmem_fuzz_##t},
const Target kTargets[] = {VOLMEM_FUZZ_TARGETS(VOLMEM_FUZZ_ROW)};

bool run_file(const Target& t, const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "error: %s: cannot open\n", p.c_str());
    return false;
  }
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  t.run(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  int failures = 0;
  for (int i = 1; i < argc;) {
    const Target* target = nullptr;
    for (const auto& t : kTargets)
      if (std::strcmp(t.name, argv[i]) == 0) target = &t;
    if (!target) {
      std::fprintf(stderr, "error: argument %d: unknown fuzz target '%s'\n", i, argv[i]);
      return 2;
    }
    size_t inputs = 0;
    for (++i; i < argc && std::strcmp(argv[i], "--") != 0; ++i) {
      const fs::path p = argv[i];
      std::error_code ec;
      if (fs::is_directory(p, ec)) {
        std::vector<fs::path> files;
        for (const auto& e : fs::recursive_directory_iterator(p))
          if (e.is_regular_file()) files.push_back(e.path());
        std::sort(files.begin(), files.end());
        for (const auto& f : files) inputs += run_file(*target, f) ? 1 : 0;
      } else if (fs::is_regular_file(p, ec)) {
        inputs += run_file(*target, p) ? 1 : 0;
      } else {
        std::fprintf(stderr, "error: %s: no such file or directory\n", p.c_str());
        ++failures;
      }
    }
    if (i < argc) ++i;  // the "--"
    std::printf("%-14s %zu inputs\n", target->name, inputs);
    if (inputs == 0) {
      std::fprintf(stderr, "error: fuzz target %s: no inputs\n", target->name);
      ++failures;
    }
  }
  return failures ? 1 : 0;
}
