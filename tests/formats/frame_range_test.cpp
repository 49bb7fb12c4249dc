// formats/frame_range.h: every form of --frames, every refusal, and the check against a trace's
// frame count (a range beyond the trace is refused, never clipped).
#include "frame_range.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "status.h"

namespace volmem {
namespace {

// The Error a call throws (fails the test when it throws none).
template <class F>
Error error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no volmem::Error thrown";
  return Error("", "", "");
}

void expect_range(const std::string& text, uint32_t first, uint32_t end) {
  const FrameRange r = parse_frame_range(text);
  EXPECT_EQ(r.first, first) << text;
  EXPECT_EQ(r.end, end) << text;
}

TEST(FrameRange, ParsesEveryForm) {
  expect_range("2:5", 2, 5);    // A:B, B exclusive
  expect_range("0:1", 0, 1);
  expect_range("3:", 3, UINT32_MAX);  // A: to the end
  expect_range(":4", 0, 4);     // :B from frame 0
  expect_range("7", 7, 8);      // A alone
  expect_range("0", 0, 1);
  expect_range(":", 0, UINT32_MAX);  // both omitted: the whole trace
  EXPECT_TRUE(parse_frame_range("3:").open_end());
  EXPECT_FALSE(parse_frame_range("3:4").open_end());
  EXPECT_TRUE(FrameRange{}.open_end());  // the default selects the whole trace
  expect_range("4294967294", 4294967294u, 4294967295u);
}

TEST(FrameRange, RefusesEveryMalformedText) {
  for (const char* text : {"", "x", "1x", "x:3", "3:x", "-1", "1:-2", "+1", " 1", "1 ", "1:2:3", "1.5",
                           "99999999999", "0:99999999999", "4294967295"}) {
    const Error e = error_of([&] { parse_frame_range(text); });
    EXPECT_EQ(e.place(), "--frames") << "'" << text << "'";
    EXPECT_TRUE(e.file().empty()) << "'" << text << "'";
  }
  const Error bad = error_of([] { parse_frame_range("1x"); });
  EXPECT_NE(bad.problem().find("'1x'"), std::string::npos) << bad.what();  // names the text given
}

TEST(FrameRange, RefusesARangeWithoutFrames) {
  for (const char* text : {"5:2", "3:3", "0:0", ":0"}) {
    const Error e = error_of([&] { parse_frame_range(text); });
    EXPECT_EQ(e.place(), "--frames") << text;
    EXPECT_NE(e.problem().find("selects no frame"), std::string::npos) << e.what();
  }
}

TEST(FrameRange, ResolvesAgainstTheTrace) {
  const FrameRange all = resolve_frame_range(FrameRange{}, 3, "t.trace");
  EXPECT_EQ(all.first, 0u);
  EXPECT_EQ(all.end, 3u);
  const FrameRange tail = resolve_frame_range(parse_frame_range("1:"), 3, "t.trace");
  EXPECT_EQ(tail.first, 1u);
  EXPECT_EQ(tail.end, 3u);
  const FrameRange last = resolve_frame_range(parse_frame_range("2"), 3, "t.trace");
  EXPECT_EQ(last.first, 2u);
  EXPECT_EQ(last.end, 3u);
  const FrameRange exact = resolve_frame_range(parse_frame_range("0:3"), 3, "t.trace");
  EXPECT_EQ(exact.first, 0u);
  EXPECT_EQ(exact.end, 3u);
  const FrameRange again = resolve_frame_range(exact, 3, "t.trace");  // resolving twice changes nothing
  EXPECT_EQ(again.first, exact.first);
  EXPECT_EQ(again.end, exact.end);
}

TEST(FrameRange, RefusesARangeBeyondTheTrace) {
  for (const char* text : {"0:5", "0:4", "3", "3:", "5:", "5:9", ":4", "4294967294"}) {
    const Error e = error_of([&] { resolve_frame_range(parse_frame_range(text), 3, "t.trace"); });
    EXPECT_EQ(e.file(), "t.trace") << text;
    EXPECT_EQ(e.place(), "--frames") << text;
    EXPECT_NE(e.problem().find("3 frames"), std::string::npos) << e.what();
  }
  const Error e = error_of([] { resolve_frame_range(parse_frame_range("0:5"), 3, "t.trace"); });
  EXPECT_NE(e.problem().find("0:5"), std::string::npos) << e.what();
}

TEST(FrameRange, ATraceWithoutFramesHasOnlyTheWholeSelection) {
  const FrameRange none = resolve_frame_range(FrameRange{}, 0, "empty.trace");
  EXPECT_EQ(none.first, 0u);
  EXPECT_EQ(none.end, 0u);
  const FrameRange again = resolve_frame_range(none, 0, "empty.trace");
  EXPECT_EQ(again.end, 0u);
  for (const char* text : {"0", "0:1", "1:"})
    EXPECT_EQ(error_of([&] { resolve_frame_range(parse_frame_range(text), 0, "empty.trace"); }).file(),
              "empty.trace")
        << text;
}

}  // namespace
}  // namespace volmem
