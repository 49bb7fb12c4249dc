// The analysis JSON writer: string escaping (RFC 8259 §7) and the caller-chosen layout.
#include <gtest/gtest.h>

#include "json_writer.h"

namespace volmem::analysis {
namespace {

TEST(JsonWriter, QuotesAndEscapesStrings) {
  EXPECT_EQ(json_quote("plain"), "\"plain\"");
  EXPECT_EQ(json_quote("a\"b\\c"), "\"a\\\"b\\\\c\"");
  EXPECT_EQ(json_quote("tab\there\nline\r"), "\"tab\\there\\nline\\r\"");
  EXPECT_EQ(json_quote(std::string("\x01\b\x1f", 3)), "\"\\u0001\\u0008\\u001f\"");
  EXPECT_EQ(json_quote("N^2·4n"), "\"N^2·4n\"");  // UTF-8 passes through
}

TEST(JsonWriter, InlineAndLineLayout) {
  JsonWriter j;
  j.begin_object();
  j.line(2).key("name").string("x\"y");
  j.line(2).key("list").begin_array().number(0.25, 9).integer(3).end_array().key("ok").boolean(true);
  j.line(2).key("rows").begin_array();
  j.line(4).begin_object().key("n").integer(uint64_t(4)).key("set").begin_object().end_object().end_object();
  j.line(4).begin_object().key("n").integer(-1).end_object();
  j.line(2).end_array().line(0).end_object();
  EXPECT_EQ(j.text(),
            "{\n  \"name\": \"x\\\"y\",\n  \"list\": [0.25, 3], \"ok\": true,\n  \"rows\": [\n"
            "    {\"n\": 4, \"set\": {}},\n    {\"n\": -1}\n  ]\n}");
}

TEST(JsonWriter, EmptyContainers) {
  JsonWriter a;
  a.begin_array().line(0).end_array();
  EXPECT_EQ(a.text(), "[\n]");
  JsonWriter o;
  o.begin_object().line(2).key("views").begin_array().line(2).end_array().line(0).end_object();
  EXPECT_EQ(o.text(), "{\n  \"views\": [\n  ]\n}");
}

}  // namespace
}  // namespace volmem::analysis
