// JSON files for protobuf messages (json_io.h), and the atomic file writer every writer uses.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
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

std::string to_json(const google::protobuf::Message& msg) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string out;
  const auto status = google::protobuf::util::MessageToJsonString(msg, &out, options);
  if (!status.ok())
    throw Error("", msg.GetTypeName(), "cannot convert to JSON: " + std::string(status.message()));
  return out;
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
