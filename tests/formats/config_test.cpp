// Text-format configs (errors with line/column, unknown fields listing valid ones, overrides) and JSON
// reports (round trip, field names, truncated and unknown-field files).
#include <gtest/gtest.h>

#include <filesystem>

#include <google/protobuf/util/message_differencer.h>

#include "json_io.h"
#include "memory.pb.h"
#include "report.pb.h"
#include "status.h"
#include "temp_dir.h"
#include "text_config.h"

namespace volmem {
namespace {

using testing::TempDir;

// Runs f, expects volmem::Error, returns its message.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no volmem::Error";
  return "";
}

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(TextConfig, ParsesNestedFieldsAndEnums) {
  pb::MemoryConfig c;
  parse_text_config("name: \"paper\"\nclock_mhz: 250\ncache { banks: 4 mapper: SPARSE }\n"
                    "rdram { request_latency_ns: 80.5 }\n# comment\nprefetch { mode: ORACLE }\n",
                    "x.pbtxt", &c);
  EXPECT_EQ(c.name(), "paper");
  EXPECT_EQ(c.clock_mhz(), 250);
  EXPECT_EQ(c.cache().banks(), 4u);
  EXPECT_EQ(c.cache().mapper(), pb::CacheConfig::SPARSE);
  EXPECT_EQ(c.rdram().request_latency_ns(), 80.5);
  EXPECT_EQ(c.prefetch().mode(), pb::PrefetchConfig::ORACLE);
  EXPECT_EQ(c.rdram().peak_bandwidth_mbs(), 500) << "unset fields keep their documented default";
}

TEST(TextConfig, EmptyFileMeansAllDefaults) {
  TempDir dir;
  pb::MemoryConfig c;
  c.set_unit_count(3);
  read_text_config(dir.write("empty.pbtxt", ""), &c);
  EXPECT_FALSE(c.has_unit_count()) << "the message is cleared first";
  EXPECT_EQ(c.unit_count(), 8u);
}

TEST(TextConfig, UnknownTopLevelFieldNamesLineAndValidFields) {
  pb::MemoryConfig c;
  const std::string e = error_of([&] { parse_text_config("unit_count: 8\nno_such_field: 3\n", "mem.pbtxt", &c); });
  EXPECT_TRUE(has(e, "mem.pbtxt: line 2 col 1: ")) << e;
  EXPECT_TRUE(has(e, "no_such_field")) << e;
  EXPECT_TRUE(has(e, "valid fields of MemoryConfig: name, clock_mhz, unit_count, subcube_edge, rdram, cache")) << e;
}

TEST(TextConfig, UnknownNestedFieldListsTheNestedMessagesFields) {
  pb::MemoryConfig c;
  const std::string e = error_of([&] { parse_text_config("clock_mhz: 200\ncache {\n  bankz: 3\n}\n", "m.pbtxt", &c); });
  EXPECT_TRUE(has(e, "m.pbtxt: line 3 col 3: ")) << e;
  EXPECT_TRUE(has(e, "valid fields of CacheConfig: banks, bank_size_voxels, blocking, mapper")) << e;
  EXPECT_FALSE(has(e, "clock_mhz")) << "lists the fields of the message where the error is: " << e;
}

TEST(TextConfig, SyntaxAndValueErrorsCarryLineAndColumn) {
  struct Case {
    const char* text;
    const char* words;
  };
  const Case cases[] = {
      {"rdram { request_latency_ns: -5 ", "line 1 col 32"},  // truncated: missing '}'
      {"rdram { latency_ns: -5 ", "no field named \"latency_ns\""},
      {"unit_count: -3\n", "line 1 col 13"},                  // negative uint32
      {"unit_count: 99999999999\n", "line 1"},                // out of range
      {"\n\ncache { mapper: NOPE }\n", "line 3"},             // unknown enum value
      {"clock_mhz: \"fast\"\n", "line 1"},                    // wrong type
      {"cache { banks: 3 } }\n", "line 1"},                   // stray brace
      {"unit_count: 8 unit_count: 9\n", "line 1"},            // singular field twice
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    pb::MemoryConfig m;
    const std::string e = error_of([&] { parse_text_config(c.text, "bad.pbtxt", &m); });
    EXPECT_TRUE(has(e, "bad.pbtxt: ")) << e;
    EXPECT_TRUE(has(e, c.words)) << e;
  }
}

TEST(TextConfig, FileErrorsNameTheFile) {
  TempDir dir;
  pb::MemoryConfig c;
  EXPECT_TRUE(has(error_of([&] { read_text_config(dir.file("missing.pbtxt"), &c); }), "missing.pbtxt: cannot open"));
  std::filesystem::create_directory(dir.file("d.pbtxt"));
  EXPECT_TRUE(has(error_of([&] { read_text_config(dir.file("d.pbtxt"), &c); }), "d.pbtxt: is a directory"));
  const std::string e = error_of([&] { read_text_config(dir.write("t.pbtxt", "rdram { latency_ns: -5 "), &c); });
  EXPECT_TRUE(has(e, dir.file("t.pbtxt") + ": line 1 col 9")) << e;
}

TEST(TextConfig, ToTextRoundTrips) {
  pb::MemoryConfig c;
  c.set_name("x");
  c.mutable_cache()->set_banks(5);
  c.mutable_prefetch()->set_mode(pb::PrefetchConfig::NONE);
  pb::MemoryConfig back;
  parse_text_config(to_text(c), "text", &back);
  EXPECT_EQ(back.SerializeAsString(), c.SerializeAsString());
  EXPECT_TRUE(has(to_text(c), "banks: 5"));
}

TEST(Override, SetsScalarsEnumsAndBoolsByPath) {
  pb::MemoryConfig c;
  apply_override("cache.banks=4", &c);
  apply_override("cache.blocking=true", &c);
  apply_override("prefetch.mode=ORACLE", &c);
  apply_override("post_cache.replacement=1", &c);
  apply_override("rdram.request_latency_ns=80.5", &c);
  apply_override("cache.bank_size_voxels=18446744073709551615", &c);
  apply_override("name=a=b", &c);  // only the first '=' splits
  EXPECT_EQ(c.cache().banks(), 4u);
  EXPECT_TRUE(c.cache().blocking());
  EXPECT_EQ(c.prefetch().mode(), pb::PrefetchConfig::ORACLE);
  EXPECT_EQ(c.post_cache().replacement(), pb::PostCacheConfig::FIFO);
  EXPECT_EQ(c.rdram().request_latency_ns(), 80.5);
  EXPECT_EQ(c.cache().bank_size_voxels(), UINT64_MAX);
  EXPECT_EQ(c.name(), "a=b");
}

TEST(Override, ErrorsListValidFieldsAndValues) {
  struct Case {
    const char* assignment;
    const char* words;
  };
  const Case cases[] = {
      {"cache.bankz=4", "unknown field 'bankz' in CacheConfig; valid fields: banks, bank_size_voxels, blocking, mapper"},
      {"cachez.banks=4", "valid fields: name, clock_mhz"},
      {"cache=4", "is a message; set one of its fields (banks"},
      {"cache.banks.x=1", "is not a message"},
      {"unit_count=-1", "not a valid uint32"},
      {"unit_count=4294967296", "out of range"},
      {"unit_count=abc", "not a valid uint32"},
      {"unit_count=", "not a valid uint32"},
      {"clock_mhz=fast", "not a finite number"},
      {"clock_mhz=inf", "not a finite number"},
      {"cache.blocking=yes", "not a bool"},
      {"prefetch.mode=SOMETIMES", "valid: NONE=0, ORACLE=1, GEOMETRIC=2"},
      {"prefetch.mode=7", "not a value of enum"},
      {"no_equals_sign", "expected path=value"},
      {"=3", "expected path=value"},
      {"cache..banks=3", "unknown field ''"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.assignment);
    pb::MemoryConfig m;
    const std::string e = error_of([&] { apply_override(c.assignment, &m); });
    EXPECT_TRUE(has(e, std::string("--set ") + c.assignment + ": ")) << e;
    EXPECT_TRUE(has(e, c.words)) << e;
  }
}

pb::ReplayReport sample_report() {
  pb::ReplayReport r;
  r.set_tool_version("0.1.0");
  r.set_trace("a.trace");
  r.set_fidelity("timing");
  r.add_models("rdram");
  r.mutable_config()->mutable_cache()->set_banks(3);
  r.mutable_totals()->set_cycles(uint64_t{1} << 40);
  r.mutable_totals()->set_fps(3.25);
  r.mutable_totals()->mutable_stall_cycles()->set_bandwidth(17);
  r.add_frames()->set_frame(2);
  r.mutable_image()->set_psnr_db(999);
  return r;
}

TEST(Json, RoundTripWithProtoFieldNamesAndAllPrimitiveFields) {
  TempDir dir;
  const pb::ReplayReport r = sample_report();
  write_json_file(dir.file("r.json"), r);
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    EXPECT_FALSE(has(e.path().string(), ".tmp.")) << "temporary left behind";
  const std::string text = testing::read_all(dir.file("r.json"));
  EXPECT_TRUE(has(text, "\"tool_version\": \"0.1.0\"")) << text;  // snake_case, whitespace
  EXPECT_TRUE(has(text, "\"stall_cycles\"")) << text;
  EXPECT_TRUE(has(text, "\"demand_miss\": 0")) << "zero fields are printed, counts as numbers: " << text;
  EXPECT_TRUE(has(text, "\"cycles\": 1099511627776")) << "a 64-bit count is a JSON number: " << text;
  EXPECT_TRUE(has(text, "\"frame_count\": 0")) << text;
  pb::ReplayReport back;
  read_json_file(dir.file("r.json"), &back);
  // proto2 defaults inside the report (the memory config) come back explicitly set: equivalent, not
  // byte-identical
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equivalent(back, r));
  EXPECT_EQ(back.totals().cycles(), uint64_t{1} << 40);
  EXPECT_EQ(to_json(back), to_json(r));
}

// Counts are JSON numbers up to 2^53 (exact in every reader), a larger 64-bit value stays a string;
// a string field holding digits is never unquoted; both forms read back.
TEST(Json, SixtyFourBitCountsAreNumbersUpTo2To53) {
  TempDir dir;
  pb::ReplayReport r;
  r.mutable_totals()->set_cycles(uint64_t{1} << 53);
  r.mutable_totals()->set_samples((uint64_t{1} << 53) + 1);
  r.set_tool_version("12345");
  r.add_models("678");
  r.add_hazard_log()->set_found(UINT64_MAX);
  const std::string text = to_json(r);
  EXPECT_TRUE(has(text, "\"cycles\": 9007199254740992")) << text;
  EXPECT_TRUE(has(text, "\"samples\": \"9007199254740993\"")) << "beyond 2^53 stays exact as a string: " << text;
  EXPECT_TRUE(has(text, "\"found\": \"18446744073709551615\"")) << text;
  EXPECT_TRUE(has(text, "\"tool_version\": \"12345\"")) << "a string field stays a string: " << text;
  EXPECT_TRUE(has(text, "\"678\"")) << text;
  testing::write_text(dir.file("new.json"), text);
  pb::ReplayReport back;
  read_json_file(dir.file("new.json"), &back);
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equivalent(back, r));
  // the quoted form of reports written before numbers
  testing::write_text(dir.file("old.json"), "{\"totals\": {\"cycles\": \"123\", \"samples\": 45}}");
  read_json_file(dir.file("old.json"), &back);
  EXPECT_EQ(back.totals().cycles(), 123u);
  EXPECT_EQ(back.totals().samples(), 45u);
}

TEST(Json, BadFilesAreErrorsNamingTheFile) {
  TempDir dir;
  struct Case {
    const char* name;
    const char* text;
    const char* words;
  };
  const Case cases[] = {
      {"trunc.json", "{\"totals\": ", "bad JSON"},
      {"unknown.json", "{\"no_such_field\": 1}", "no_such_field"},
      {"type.json", "{\"frame_count\": \"many\"}", "bad JSON"},
      {"notjson.json", "hello", "bad JSON"},
      {"empty.json", "", "empty"},
      {"blank.json", "  \n", "empty"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string p = dir.write(c.name, c.text);
    pb::ReplayReport r;
    const std::string e = error_of([&] { read_json_file(p, &r); });
    EXPECT_TRUE(has(e, p + ": ")) << e;
    EXPECT_TRUE(has(e, c.words)) << e;
  }
  pb::ReplayReport r;
  EXPECT_TRUE(has(error_of([&] { read_json_file(dir.file("missing.json"), &r); }), "missing.json: cannot open"));
  EXPECT_TRUE(has(error_of([&] { read_json_file(dir.path().string(), &r); }), "is a directory"));
  EXPECT_TRUE(has(error_of([&] { write_json_file(dir.file("no/such/dir/r.json"), r); }), "r.json"));
}

TEST(AtomicWrite, ReplacesTheFileWhole) {
  TempDir dir;
  const std::string p = dir.file("f.bin");
  write_file_atomically(p, "first version, longer");
  write_file_atomically(p, "second");
  EXPECT_EQ(testing::read_all(p), "second");
  EXPECT_EQ(read_file_bytes(p), "second");
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
  EXPECT_EQ(entries, 1u);
}

}  // namespace
}  // namespace volmem
