// The volume a trace was recorded from, opened again (replay's data fidelity; analysis report's
// re-recordings). The header keeps the spec as typed and, for a relative file: path, the spec resolved
// at record time (VolumeRef.resolved_spec, FORMAT.md §5 HEADER); every error says where the spec came from.
#pragma once
#include <memory>
#include <string>

#include "trace.pb.h"
#include "volume.h"

namespace volmem {

struct RecordedVolume {
  std::unique_ptr<VolumeSource> source;
  std::string spec;    // the spec it was opened from
  std::string origin;  // where that spec came from: "--volume" or "the trace header"
};

// The spec to open for a trace's volume: the resolved spec when its file exists (or it is procedural),
// else the spec as typed when that file exists here (the trace and its volume moved together), else
// the resolved spec (whose "cannot open" is then the honest error).
std::string recorded_volume_spec(const pb::VolumeRef& ref);

// Opens override_spec when given (replay run --volume: a moved file), else recorded_volume_spec(ref).
// A failure throws Error(trace_path, "header volume" or "--volume SPEC", ...) naming the origin of the
// spec, both specs of the header, and (for the header's) how to point at a moved file.
RecordedVolume open_recorded_volume(const pb::VolumeRef& ref, const std::string& trace_path,
                                    const std::string& override_spec);

}  // namespace volmem
