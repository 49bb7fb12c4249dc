// Protobuf messages as JSON files (reports). Written with the proto field names (snake_case), every
// field printed, counts as JSON numbers, by the output-path rules of output_file.h; read back with errors naming the file and problem.
#pragma once
#include <string>

#include <google/protobuf/message.h>

namespace volmem {

// Every 64-bit integer field is written as a JSON number (protobuf's JSON mapping would quote it),
// except a value beyond 2^53, which stays a string so that no reader rounds it. pretty = false: one line.
std::string to_json(const google::protobuf::Message& msg, bool pretty = true);
// The rewrite to_json applies to protobuf's JSON text of a message of `type`.
std::string unquote_int64_fields(const std::string& protobuf_json, const google::protobuf::Descriptor* type);
void write_json_file(const std::string& path, const google::protobuf::Message& msg);
// 64-bit integers may be numbers or strings (reports written before 2026-12-18 quote them).
// Throws volmem::Error("<file>: <problem>") on a missing file, a directory, bad JSON, unknown fields.
void read_json_file(const std::string& path, google::protobuf::Message* msg);

// Writes bytes to path by the output-path rules of output_file.h: a regular file or new path through a
// temporary name renamed over it (never a half-written file under path), a symlink's target likewise,
// a device, FIFO or socket directly, "-" to stdout; a second concurrent writer is refused.
void write_file_atomically(const std::string& path, const std::string& bytes);

// Reads a whole file. Throws volmem::Error("<file>: <problem>") on a missing file, a directory or a
// read error (an empty file is returned as an empty string; callers decide whether that is valid).
std::string read_file_bytes(const std::string& path);

}  // namespace volmem
