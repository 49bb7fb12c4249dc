// A string as a JSON string literal (RFC 8259 §7): quoted, with '"' and '\\' escaped, \n, \t and \r by
// name and the other control characters as \u00XX. The hand-laid-out JSON outputs (tracegen info, the
// analysis tools' json_writer.h) share it, so a name from a file or the command line cannot break them.
#pragma once
#include <cstdio>
#include <string>
#include <string_view>

namespace volmem {

inline std::string json_quote(std::string_view s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += char(c);
        }
    }
  }
  return out + "\"";
}

}  // namespace volmem
