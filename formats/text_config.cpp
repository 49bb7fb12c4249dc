// Protobuf text-format configuration files (text_config.h). The parser's errors are collected with
// their line and column; an unknown field's error is extended with the valid fields of the message it
// occurred in, looked up in the descriptor pool.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <memory>

#include "json_io.h"
#include "status.h"
#include "text_config.h"

namespace volmem {

namespace gp = google::protobuf;

namespace {

std::string field_list(const gp::Descriptor* d) {
  std::string s;
  for (int i = 0; i < d->field_count(); ++i) s += (i ? ", " : "") + d->field(i)->name();
  return s.empty() ? "(none)" : s;
}

// Keeps the first error (the parser stops there anyway; later ones are consequences).
class FirstErrorCollector : public gp::io::ErrorCollector {
 public:
  void AddError(int line, gp::io::ColumnNumber column, const std::string& message) override {
    if (has_error_) return;
    has_error_ = true;
    line_ = line;
    column_ = column;
    message_ = message;
  }
  void AddWarning(int, gp::io::ColumnNumber, const std::string&) override {}

  bool has_error() const { return has_error_; }
  int line() const { return line_; }
  int column() const { return column_; }
  const std::string& message() const { return message_; }

 private:
  bool has_error_ = false;
  int line_ = -1;
  int column_ = 0;
  std::string message_;
};

// protobuf says: Message type "volmem.pb.CacheConfig" has no field named "bankz".
// Add the valid field names of that message.
std::string explain(const std::string& message, const gp::Message& root) {
  const std::string marker = "Message type \"";
  const size_t m = message.find(marker);
  if (m == std::string::npos || message.find("has no field named") == std::string::npos) return message;
  const size_t start = m + marker.size();
  const size_t end = message.find('"', start);
  if (end == std::string::npos) return message;
  const std::string type = message.substr(start, end - start);
  const gp::Descriptor* d = root.GetDescriptor()->file()->pool()->FindMessageTypeByName(type);
  if (!d) return message;
  std::string out = message;
  while (!out.empty() && (out.back() == '.' || out.back() == ' ')) out.pop_back();
  return out + "; valid fields of " + d->name() + ": " + field_list(d);
}

std::string line_text(const std::string& text, int line);

// The parser reports an unknown field at the column after its name; point at the name itself.
int error_column(const std::string& text, int line, int column, const std::string& message) {
  const std::string marker = "has no field named \"";
  const size_t m = message.find(marker);
  if (m == std::string::npos) return column;
  const size_t name_start = m + marker.size();
  const std::string name = message.substr(name_start, message.find('"', name_start) - name_start);
  if (name.empty()) return column;
  const std::string row = line_text(text, line);
  const size_t at = row.rfind(name, static_cast<size_t>(std::max(column, 0)));
  return at == std::string::npos ? column : static_cast<int>(at);
}

std::string line_text(const std::string& text, int line) {
  size_t pos = 0;
  for (int l = 0; l < line && pos != std::string::npos; ++l) {
    pos = text.find('\n', pos);
    if (pos != std::string::npos) ++pos;
  }
  if (pos == std::string::npos) return "";
  return text.substr(pos, text.find('\n', pos) - pos);
}

// For a bad value ("Expected integer, got: -"), the field it was meant for: the last "name:" before
// the column on that line.
std::string field_before(const std::string& row, int column) {
  size_t end = std::min(row.size(), static_cast<size_t>(std::max(column, 0)));
  const size_t colon = row.rfind(':', end == 0 ? 0 : end - 1);
  if (colon == std::string::npos) return "";
  size_t stop = colon;
  while (stop > 0 && row[stop - 1] == ' ') --stop;
  size_t start = stop;
  while (start > 0 && (std::isalnum(static_cast<unsigned char>(row[start - 1])) || row[start - 1] == '_')) --start;
  return row.substr(start, stop - start);
}

// Makes the parser's message self-explanatory: end of input, and which field a bad value was for.
std::string polish(const std::string& message, const std::string& text, int line, int column) {
  std::string m = message;
  if (m.size() >= 5 && m.compare(m.size() - 5, 5, "got: ") == 0) return m + "end of input (unclosed '{'?)";
  const bool value_error = (m.rfind("Expected ", 0) == 0 && m.rfind("Expected identifier", 0) != 0) ||
                           m.rfind("Integer out of range", 0) == 0 || m.rfind("Invalid ", 0) == 0;
  if (value_error) {
    const std::string field = field_before(line_text(text, line), column);
    if (!field.empty()) m += " (value of field " + field + ")";
  }
  return m;
}

}  // namespace

namespace {

void parse_text(const std::string& text, const std::string& name, gp::Message* msg,
                gp::TextFormat::ParseInfoTree* locations) {
  msg->Clear();
  FirstErrorCollector errors;
  gp::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  if (locations) parser.WriteLocationsTo(locations);
  parser.AllowUnknownField(false);
  parser.AllowUnknownExtension(false);
  const bool ok = parser.ParseFromString(text, msg);
  if (ok && !errors.has_error()) return;
  msg->Clear();
  if (!errors.has_error()) throw Error(name, "", "not a valid " + msg->GetTypeName() + " text-format config");
  std::string place;
  if (errors.line() >= 0)
    place = "line " + std::to_string(errors.line() + 1) + " col " +
            std::to_string(error_column(text, errors.line(), errors.column(), errors.message()) + 1);
  throw Error(name, place, polish(explain(errors.message(), *msg), text, errors.line(), errors.column()));
}

std::string scalar_text(const gp::Message& msg, const gp::FieldDescriptor* f) {
  const gp::Reflection* r = msg.GetReflection();
  using FD = gp::FieldDescriptor;
  char buf[64];
  switch (f->cpp_type()) {
    case FD::CPPTYPE_INT32: return std::to_string(r->GetInt32(msg, f));
    case FD::CPPTYPE_INT64: return std::to_string(r->GetInt64(msg, f));
    case FD::CPPTYPE_UINT32: return std::to_string(r->GetUInt32(msg, f));
    case FD::CPPTYPE_UINT64: return std::to_string(r->GetUInt64(msg, f));
    // shortest text that reads back to the same value, so a file and the equivalent --set agree bit for bit
    case FD::CPPTYPE_DOUBLE: return std::string(buf, std::to_chars(buf, buf + sizeof buf, r->GetDouble(msg, f)).ptr);
    case FD::CPPTYPE_FLOAT: return std::string(buf, std::to_chars(buf, buf + sizeof buf, r->GetFloat(msg, f)).ptr);
    case FD::CPPTYPE_BOOL: return r->GetBool(msg, f) ? "true" : "false";
    case FD::CPPTYPE_STRING: return r->GetString(msg, f);
    case FD::CPPTYPE_ENUM: return r->GetEnum(msg, f)->name();
    case FD::CPPTYPE_MESSAGE: break;
  }
  return "";
}

// The set fields of msg as "a.b.c=value" assignments, in field order.
void flatten(const gp::Message& msg, const std::string& prefix, const gp::TextFormat::ParseInfoTree* locations,
             const std::string& path, std::vector<std::string>* out) {
  std::vector<const gp::FieldDescriptor*> fields;
  msg.GetReflection()->ListFields(msg, &fields);
  for (const gp::FieldDescriptor* f : fields) {
    if (f->is_repeated()) {
      const int line = locations ? locations->GetLocation(f, 0).line : -1;
      throw Error(path, line >= 0 ? "line " + std::to_string(line + 1) : "",
                  "field " + prefix + f->name() + " is repeated; overrides set single fields only (as --set)");
    }
    if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE)
      flatten(msg.GetReflection()->GetMessage(msg, f), prefix + f->name() + ".",
              locations ? locations->GetTreeForNested(f, -1) : nullptr, path, out);
    else
      out->push_back(prefix + f->name() + "=" + scalar_text(msg, f));
  }
}

}  // namespace

void parse_text_config(const std::string& text, const std::string& name, gp::Message* msg) {
  parse_text(text, name, msg, nullptr);
}

std::vector<std::string> read_override_file(const std::string& path, const gp::Message& prototype) {
  const std::string text = read_file_bytes(path);
  std::unique_ptr<gp::Message> partial(prototype.New());
  gp::TextFormat::ParseInfoTree locations;
  parse_text(text, path, partial.get(), &locations);
  std::vector<std::string> assignments;
  flatten(*partial, "", &locations, path, &assignments);
  if (assignments.empty())
    throw Error(path, "", "sets no field; an overrides file is a partial " + prototype.GetDescriptor()->name() +
                              " in text format, e.g. cache { banks: 4 }");
  return assignments;
}

void read_text_config(const std::string& path, gp::Message* msg) {
  parse_text_config(read_file_bytes(path), path, msg);
}

namespace {

[[noreturn]] void override_error(const std::string& assignment, const std::string& problem) {
  throw Error("", "--set " + assignment, problem);
}

template <class T>
T parse_integer(const std::string& assignment, const std::string& text, const gp::FieldDescriptor* f) {
  T v{};
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || p != end || ec != std::errc())
    override_error(assignment, "'" + text + "' is not a valid " + f->type_name() + " for field " + f->name() +
                                   (ec == std::errc::result_out_of_range ? " (out of range)" : ""));
  return v;
}

double parse_real(const std::string& assignment, const std::string& text, const gp::FieldDescriptor* f) {
  double v = 0;
  const char* end = text.data() + text.size();
  auto [p, ec] = std::from_chars(text.data(), end, v);
  if (text.empty() || p != end || ec != std::errc() || !std::isfinite(v))
    override_error(assignment, "'" + text + "' is not a finite number for field " + f->name());
  if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_FLOAT && std::fabs(v) > std::numeric_limits<float>::max())
    override_error(assignment, "'" + text + "' is out of range for float field " + f->name());
  return v;
}

void set_scalar(const std::string& assignment, gp::Message* msg, const gp::FieldDescriptor* f, const std::string& value) {
  const gp::Reflection* r = msg->GetReflection();
  using FD = gp::FieldDescriptor;
  switch (f->cpp_type()) {
    case FD::CPPTYPE_INT32: r->SetInt32(msg, f, parse_integer<int32_t>(assignment, value, f)); return;
    case FD::CPPTYPE_INT64: r->SetInt64(msg, f, parse_integer<int64_t>(assignment, value, f)); return;
    case FD::CPPTYPE_UINT32: r->SetUInt32(msg, f, parse_integer<uint32_t>(assignment, value, f)); return;
    case FD::CPPTYPE_UINT64: r->SetUInt64(msg, f, parse_integer<uint64_t>(assignment, value, f)); return;
    case FD::CPPTYPE_DOUBLE: r->SetDouble(msg, f, parse_real(assignment, value, f)); return;
    case FD::CPPTYPE_FLOAT: r->SetFloat(msg, f, static_cast<float>(parse_real(assignment, value, f))); return;
    case FD::CPPTYPE_BOOL:
      if (value == "true" || value == "1") r->SetBool(msg, f, true);
      else if (value == "false" || value == "0") r->SetBool(msg, f, false);
      else override_error(assignment, "'" + value + "' is not a bool for field " + f->name() + " (true, false, 1, 0)");
      return;
    case FD::CPPTYPE_STRING: r->SetString(msg, f, value); return;
    case FD::CPPTYPE_ENUM: {
      const gp::EnumDescriptor* e = f->enum_type();
      const gp::EnumValueDescriptor* v = e->FindValueByName(value);
      if (!v) {
        int number = 0;
        const char* end = value.data() + value.size();
        auto [p, ec] = std::from_chars(value.data(), end, number);
        if (!value.empty() && p == end && ec == std::errc()) v = e->FindValueByNumber(number);
      }
      if (!v) {
        std::string names;
        for (int i = 0; i < e->value_count(); ++i)
          names += (i ? ", " : "") + e->value(i)->name() + "=" + std::to_string(e->value(i)->number());
        override_error(assignment, "'" + value + "' is not a value of enum " + e->name() + " (valid: " + names + ")");
      }
      r->SetEnum(msg, f, v);
      return;
    }
    case FD::CPPTYPE_MESSAGE: break;
  }
  override_error(assignment, "field " + f->name() + " is a message; set one of its fields (" +
                                 field_list(f->message_type()) + ")");
}

}  // namespace

void apply_override(const std::string& assignment, gp::Message* msg) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) override_error(assignment, "expected path=value, for example cache.banks=4");
  const std::string path = assignment.substr(0, eq), value = assignment.substr(eq + 1);
  gp::Message* current = msg;
  size_t start = 0;
  for (;;) {
    const size_t dot = path.find('.', start);
    const std::string name = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    const gp::Descriptor* d = current->GetDescriptor();
    const gp::FieldDescriptor* f = name.empty() ? nullptr : d->FindFieldByName(name);
    if (!f)
      override_error(assignment, "unknown field '" + name + "' in " + d->name() + "; valid fields: " + field_list(d));
    if (f->is_repeated()) override_error(assignment, "field " + name + " is repeated; overrides set single fields only");
    if (dot == std::string::npos) {
      set_scalar(assignment, current, f, value);
      return;
    }
    if (f->cpp_type() != gp::FieldDescriptor::CPPTYPE_MESSAGE)
      override_error(assignment, "field " + name + " is not a message, so '" + path.substr(dot + 1) + "' cannot follow it");
    current = current->GetReflection()->MutableMessage(current, f);
    start = dot + 1;
  }
}

std::string to_text(const gp::Message& msg) {
  std::string out;
  gp::TextFormat::PrintToString(msg, &out);
  return out;
}

}  // namespace volmem
