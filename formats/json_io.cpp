// JSON files for protobuf messages (json_io.h), and the atomic file writer every writer uses.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cctype>
#include <cstring>

#include <google/protobuf/util/json_util.h>

#include "json_io.h"
#include "output_file.h"
#include "status.h"

namespace volmem {

std::string read_file_bytes(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw sys_error(path, "", "cannot open", errno);
  struct stat st;
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    throw sys_error(path, "", "cannot stat", err);
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw Error(path, "", "is a directory, not a file");
  }
  std::string out;
  if (S_ISREG(st.st_mode)) out.reserve(static_cast<size_t>(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t r = ::read(fd, buf, sizeof buf);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      const int err = errno;
      ::close(fd);
      throw sys_error(path, "byte " + std::to_string(out.size()), "read failed", err);
    }
    if (r == 0) break;
    out.append(buf, static_cast<size_t>(r));
  }
  ::close(fd);
  return out;
}

void write_file_atomically(const std::string& path, const std::string& bytes) { write_output_file(path, bytes); }

namespace {

using google::protobuf::Descriptor;
using google::protobuf::FieldDescriptor;

bool is_64bit_integer(const FieldDescriptor* f) {
  return f && (f->cpp_type() == FieldDescriptor::CPPTYPE_INT64 || f->cpp_type() == FieldDescriptor::CPPTYPE_UINT64);
}

// Rewrites protobuf's JSON (which quotes every 64-bit integer, "cycles": "123") so that 64-bit
// integer fields are JSON numbers ("cycles": 123) like every other count: jq comparisons and Python
// arithmetic then work on them. A value beyond 2^53 would not survive a reader that parses numbers
// as doubles (jq, JavaScript), so it stays a string, exact for every reader (no count in a report
// comes near: 2^53 cycles at 200 MHz is 1.4 years). The walk follows the message's descriptor, so a
// string field whose text happens to be digits is never touched. `text` is the printer's output:
// well-formed JSON whose keys are proto field names.
class Int64Unquoter {
 public:
  explicit Int64Unquoter(const std::string& text) : in_(text) {}

  std::string run(const Descriptor* root) {
    value(root, nullptr);
    out_.append(in_, pos_, std::string::npos);
    return std::move(out_);
  }

 private:
  static constexpr uint64_t kExactDoubleLimit = uint64_t(1) << 53;

  void copy_whitespace() {
    while (pos_ < in_.size() && std::isspace(static_cast<unsigned char>(in_[pos_]))) out_ += in_[pos_++];
  }

  // Copies a JSON string token (with its quotes) and returns its unescaped-enough content (field
  // names and integer texts never contain escapes).
  std::string string_token() {
    const size_t start = pos_++;
    while (pos_ < in_.size() && in_[pos_] != '"') pos_ += in_[pos_] == '\\' ? 2 : 1;
    ++pos_;
    out_.append(in_, start, pos_ - start);
    return in_.substr(start + 1, pos_ - start - 2);
  }

  static bool exact_integer_text(const std::string& s) {
    size_t i = s[0] == '-' ? 1 : 0;
    if (i == s.size() || s.size() - i > 16) return false;  // 16 digits: below 10^16, checked below
    for (size_t k = i; k < s.size(); ++k)
      if (!std::isdigit(static_cast<unsigned char>(s[k]))) return false;
    return std::stoull(s.substr(i)) <= kExactDoubleLimit;
  }

  // One JSON value. `message` is the value's message type (an object to walk) or null; `field` the
  // scalar field it belongs to, or null.
  void value(const Descriptor* message, const FieldDescriptor* field) {
    copy_whitespace();
    if (pos_ >= in_.size()) return;
    const char c = in_[pos_];
    if (c == '{') {
      object(message, field);
    } else if (c == '[') {
      out_ += in_[pos_++];
      for (;;) {
        copy_whitespace();
        if (in_[pos_] == ']') break;
        value(message, field);
        copy_whitespace();
        if (in_[pos_] == ',') out_ += in_[pos_++];
      }
      out_ += in_[pos_++];
    } else if (c == '"') {
      const size_t mark = out_.size();
      const std::string text = string_token();
      if (is_64bit_integer(field) && exact_integer_text(text)) out_.replace(mark, std::string::npos, text);
    } else {
      while (pos_ < in_.size() && !std::strchr(",]} \t\r\n", in_[pos_])) out_ += in_[pos_++];
    }
  }

  // An object: a message (keys are its fields) or a map field (keys are map keys; values are the
  // entry's value field). Well-known types and anything unknown are copied unchanged.
  void object(const Descriptor* message, const FieldDescriptor* map_field) {
    const Descriptor* map_entry = map_field && map_field->is_map() ? map_field->message_type() : nullptr;
    out_ += in_[pos_++];
    for (;;) {
      copy_whitespace();
      if (in_[pos_] == '}') break;
      const std::string key = string_token();
      copy_whitespace();
      out_ += in_[pos_++];  // ':'
      const FieldDescriptor* f = nullptr;
      if (map_entry) {
        f = map_entry->FindFieldByName("value");
      } else if (message) {
        f = message->FindFieldByName(key);
      }
      const Descriptor* sub = f && f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE && !f->is_map()
                                  ? f->message_type() : nullptr;
      if (sub && sub->file()->name().rfind("google/protobuf/", 0) == 0) sub = nullptr, f = nullptr;
      value(sub, f);
      copy_whitespace();
      if (in_[pos_] == ',') out_ += in_[pos_++];
    }
    out_ += in_[pos_++];
  }

  const std::string& in_;
  size_t pos_ = 0;
  std::string out_;
};

}  // namespace

std::string unquote_int64_fields(const std::string& protobuf_json, const google::protobuf::Descriptor* type) {
  return Int64Unquoter(protobuf_json).run(type);
}

std::string to_json(const google::protobuf::Message& msg, bool pretty) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = pretty;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string out;
  const auto status = google::protobuf::util::MessageToJsonString(msg, &out, options);
  if (!status.ok())
    throw Error("", msg.GetTypeName(), "cannot convert to JSON: " + std::string(status.message()));
  return unquote_int64_fields(out, msg.GetDescriptor());
}

void write_json_file(const std::string& path, const google::protobuf::Message& msg) {
  std::string text = to_json(msg);
  if (text.empty() || text.back() != '\n') text += '\n';
  write_file_atomically(path, text);
}

void read_json_file(const std::string& path, google::protobuf::Message* msg) {
  const std::string text = read_file_bytes(path);
  msg->Clear();
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw Error(path, "", "empty file (expected a JSON " + msg->GetTypeName() + ")");
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(text, msg, options);
  if (!status.ok()) {
    msg->Clear();
    throw Error(path, "", "bad JSON for " + msg->GetTypeName() + ": " + std::string(status.message()));
  }
}

}  // namespace volmem
