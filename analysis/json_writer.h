// JSON text written value by value, for the analysis outputs whose layout is fixed (members one per
// line at the top, small objects on one line): the caller chooses where a line breaks, the writer
// puts in the commas and escapes every string (json_text.h), so a name or a value from the command
// line or a file name cannot break the document.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "json_text.h"

namespace volmem::analysis {

class JsonWriter {
 public:
  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  // The member name of the next value inside an object.
  JsonWriter& key(std::string_view name);
  JsonWriter& string(std::string_view v);
  // A number as format_number(v, digits) writes it (integers without decimals; the callers' values
  // are finite, a non-finite one would print as nan or inf).
  JsonWriter& number(double v, int digits = 6);
  JsonWriter& integer(int64_t v);
  JsonWriter& integer(uint64_t v);
  JsonWriter& integer(uint32_t v) { return integer(uint64_t(v)); }
  JsonWriter& integer(int v) { return integer(int64_t(v)); }
  JsonWriter& boolean(bool v);
  // A number the caller already formatted with format_number.
  JsonWriter& number_text(std::string_view formatted);
  // The next element (or, before it, the closing bracket) starts a new line indented by `indent`
  // spaces; without it elements are separated by ", " and brackets follow directly.
  JsonWriter& line(int indent);

  // The text so far; complete when every container is closed.
  const std::string& text() const { return out_; }

 private:
  void element();  // the separator before a value or key
  void open(char bracket);
  void close(char bracket);

  std::string out_;
  std::vector<bool> first_;   // per open container: nothing written in it yet
  bool after_key_ = false;    // the next value belongs to the key just written
  int break_ = -1;            // indent of a requested line break, -1: none
};

}  // namespace volmem::analysis
