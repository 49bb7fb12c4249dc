// Protobuf text-format configuration files, checked against their schema. Errors name the file, the
// line and the field; unknown fields are rejected with the list of valid ones. Command-line
// overrides ("--set cache.banks=4") set single fields by dotted path.
#pragma once
#include <string>
#include <vector>

#include <google/protobuf/message.h>

namespace volmem {

// Parses the text-format file at path into msg (cleared first). Throws volmem::Error
// ("<file>: line <l> col <c>: <problem>") on a missing/unreadable file, a directory, a syntax error, an
// unknown field (listing the message's valid fields) or a bad value.
void read_text_config(const std::string& path, google::protobuf::Message* msg);

// Same for text already in memory; `name` stands in for the file name in errors.
void parse_text_config(const std::string& text, const std::string& name, google::protobuf::Message* msg);

// An overrides file (--set-file F.pbtxt): a partial message in text format, e.g.
//   cache { banks: 4 }  rdram { request_latency_ns: 60 }
// read as prototype's type and returned as the "a.b.c=value" assignments apply_override takes, one per
// field it sets (field order), so --set-file F and the equivalent --set flags give the same config.
// Throws volmem::Error naming the file and line for what read_text_config refuses, for a repeated
// field (--set sets single fields only) and for a file that sets no field.
std::vector<std::string> read_override_file(const std::string& path, const google::protobuf::Message& prototype);

// Applies "a.b.c=value" to msg: walks singular message fields, sets a scalar or enum (by name or
// number) field. Throws volmem::Error ("--set a.b.c=value: <problem>") for unknown paths (listing
// the valid fields at that level) and bad values.
void apply_override(const std::string& assignment, google::protobuf::Message* msg);

// Text form of msg (for reports and --dump-config).
std::string to_text(const google::protobuf::Message& msg);

}  // namespace volmem
