#include "trace_volume.h"

#include <filesystem>

#include "status.h"

namespace volmem {
namespace {

// A procedural spec has no file; a file spec's file must exist to be worth trying.
bool spec_file_exists(const std::string& spec) {
  const std::string path = volume_spec_file_path(spec);
  std::error_code ec;
  return path.empty() || std::filesystem::exists(path, ec);
}

}  // namespace

std::string recorded_volume_spec(const pb::VolumeRef& ref) {
  const std::string& typed = ref.spec();
  if (!ref.has_resolved_spec() || ref.resolved_spec() == typed) return typed;
  if (spec_file_exists(ref.resolved_spec())) return ref.resolved_spec();
  if (spec_file_exists(typed)) return typed;
  return ref.resolved_spec();
}

RecordedVolume open_recorded_volume(const pb::VolumeRef& ref, const std::string& trace_path,
                                    const std::string& override_spec) {
  RecordedVolume v;
  if (!override_spec.empty()) {
    v.spec = override_spec;
    v.origin = "--volume";
    try {
      v.source = open_volume(v.spec);
    } catch (const Error& e) {
      throw Error("", "--volume " + override_spec, Error::format(e.file(), e.place(), e.problem()), e.kind());
    }
    return v;
  }
  v.spec = recorded_volume_spec(ref);
  v.origin = "the trace header";
  try {
    v.source = open_volume(v.spec);
  } catch (const Error& e) {
    std::string recorded = v.spec;
    if (ref.has_resolved_spec() && ref.resolved_spec() != ref.spec())
      recorded = ref.spec() + " (resolved at record time to " + ref.resolved_spec() + ")";
    const std::string problem = Error::format(e.file(), e.place(), e.problem());
    throw Error(trace_path, "header volume",
                "volume " + recorded + " from the trace header: " + problem +
                    "; pass --volume SPEC to point at a moved file",
                e.kind());
  }
  return v;
}

}  // namespace volmem
