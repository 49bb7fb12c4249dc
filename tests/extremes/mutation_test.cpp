// Randomised mutation (issue 7 item 6), in process so it runs under ASan/UBSan in CI: thousands of
// mutations of a valid trace (byte flips, overwrites, truncation, insertion, deletion) through the
// trace reader, and of a valid memory config through the text-config parser and validation. The only
// acceptable outcomes are success or volmem::Error; anything else (another exception, a crash, a
// sanitizer report) fails. Each test stays under ~5 s.
#include <random>

#include "extremes_util.h"
#include "replay.h"
#include "text_config.h"

namespace extremes {
namespace {

std::string mutate(std::string s, std::mt19937& rng) {
  const int kind = int(rng() % 5);
  auto pos = [&] { return s.empty() ? size_t(0) : size_t(rng() % s.size()); };
  switch (kind) {
    case 0: if (!s.empty()) s[pos()] ^= char(1u << (rng() % 8)); break;               // bit flip
    case 1: for (int i = 0; i < 8 && !s.empty(); ++i) s[pos()] = char(rng()); break;  // scattered bytes
    case 2: s.resize(pos()); break;                                                     // truncation
    case 3: s.insert(pos(), std::string(1 + rng() % 16, char(rng()))); break;          // insertion
    default: if (!s.empty()) { const size_t p = pos(); s.erase(p, 1 + rng() % 32); } // deletion
  }
  return s;
}

TEST(Mutation, TraceReaderSurvivesThousandsOfMutations) {
  TempDir dir;
  vt::RecordRequest r = request("marschner-lobb:size=8", 8, 8);
  r.path_spec = "orbit:frames=2";
  r.out = dir.file("good.trace");
  vt::run_recording(r);
  const std::string good = read_all(r.out);
  std::mt19937 rng(12345);
  // A fixed count, not a time budget: a loaded machine must not change what the test checks.
  int n = 0, refused = 0;
  for (; n < 1000; ++n) {
    const std::string path = dir.write("m.trace", mutate(good, rng));
    try {
      volmem::TraceReader reader(path);
      for (uint32_t f = 0; f < reader.frame_count(); ++f) {
        reader.read_frame(f, {});
        if (reader.has_image(f)) reader.read_image(f);
      }
    } catch (const volmem::Error&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, n / 2) << "most mutations must be detected";
  std::printf("%d trace mutations, %d refused\n", n, refused);
}

TEST(Mutation, ConfigParserSurvivesThousandsOfMutations) {
  const std::string good = read_all(memory_config("paper"));
  std::mt19937 rng(777);
  int n = 0, refused = 0;
  for (; n < 2000; ++n) {
    std::string text = mutate(good, rng);
    if (rng() % 2) text = mutate(text, rng);
    try {
      volmem::pb::MemoryConfig c;
      volmem::parse_text_config(text, "mutated.pbtxt", &c);
      volmem::replay::validate_memory_config(c, "mutated.pbtxt");
    } catch (const volmem::Error& e) {
      EXPECT_NE(std::string(e.what()).find("mutated.pbtxt"), std::string::npos) << e.what();
      ++refused;
    }
  }
  EXPECT_GT(refused, 0);
  std::printf("%d config mutations, %d refused\n", n, refused);
}

}  // namespace
}  // namespace extremes
