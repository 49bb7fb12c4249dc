#include "json_writer.h"

#include "format_util.h"

namespace volmem::analysis {

void JsonWriter::element() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!first_.empty()) {
    if (!first_.back()) out_ += break_ >= 0 ? "," : ", ";
    first_.back() = false;
  }
  if (break_ >= 0) out_ += "\n" + std::string(size_t(break_), ' ');
  break_ = -1;
}

void JsonWriter::open(char bracket) {
  element();
  out_ += bracket;
  first_.push_back(true);
}

void JsonWriter::close(char bracket) {
  if (break_ >= 0) out_ += "\n" + std::string(size_t(break_), ' ');
  break_ = -1;
  first_.pop_back();
  out_ += bracket;
}

JsonWriter& JsonWriter::begin_object() {
  open('{');
  return *this;
}

JsonWriter& JsonWriter::end_object() {
  close('}');
  return *this;
}

JsonWriter& JsonWriter::begin_array() {
  open('[');
  return *this;
}

JsonWriter& JsonWriter::end_array() {
  close(']');
  return *this;
}

JsonWriter& JsonWriter::key(std::string_view name) {
  element();
  out_ += json_quote(name) + ": ";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::string(std::string_view v) {
  element();
  out_ += json_quote(v);
  return *this;
}

JsonWriter& JsonWriter::number(double v, int digits) {
  element();
  out_ += format_number(v, digits);
  return *this;
}

JsonWriter& JsonWriter::integer(int64_t v) {
  element();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::integer(uint64_t v) {
  element();
  out_ += std::to_string(v);
  return *this;
}

JsonWriter& JsonWriter::boolean(bool v) {
  element();
  out_ += v ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::number_text(std::string_view formatted) {
  element();
  out_ += formatted;
  return *this;
}

JsonWriter& JsonWriter::line(int indent) {
  break_ = indent;
  return *this;
}

}  // namespace volmem::analysis
