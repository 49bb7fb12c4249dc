#include "report_text.h"

#include <cstdio>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include "stall_causes.h"

namespace volmem::replay {

namespace {
std::string fmt(const char* f, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, f, args...);
  return buf;
}
unsigned long long u(uint64_t v) { return static_cast<unsigned long long>(v); }

// The table's columns carry the report's JSON field names (`analysis compare`'s metric names: stall.<cause>
// for totals.stall_cycles.<cause>), each over the unit compare gives it, so one vocabulary serves the
// table, the JSON and compare.
constexpr int kStallWidth = 22;  // fits "stall.port_contention"

std::string row(const char* label, const pb::FrameStats& s) {
  std::string out = fmt("%-6s %12llu %12llu %12llu %10.3f", label, u(s.samples()), u(s.cycles()),
                        u(s.ideal_cycles()), s.fps());
  for (const StallCause& c : kStallCauses) out += fmt(" %*llu", kStallWidth, u(c.of(s.stall_cycles())));
  return out + fmt(" %8llu %13llu %16llu %15llu\n", u(s.hazards()), u(s.subcube_fills()), u(s.main_cache_reads()),
                   u(s.post_cache_hits()));
}

std::string header() {
  std::string names = fmt("%-6s %12s %12s %12s %10s", "frame", "samples", "cycles", "ideal_cycles", "fps");
  std::string units = fmt("%-6s %12s %12s %12s %10s", "", "(samples)", "(cycles)", "(cycles)", "(frames/s)");
  for (const StallCause& c : kStallCauses) {
    names += fmt(" %*s", kStallWidth, ("stall." + std::string(c.name)).c_str());
    units += fmt(" %*s", kStallWidth, "(cycles)");
  }
  names += fmt(" %8s %13s %16s %15s\n", "hazards", "subcube_fills", "main_cache_reads", "post_cache_hits");
  units += fmt(" %8s %13s %16s %15s\n", "(reads)", "(fills)", "(reads)", "(reads)");
  return names + units;
}
}  // namespace

// Sizes are IEC: MiB = 2^20 bytes, KiB = 2^10 bytes (SRAM bits / 8), as in `analysis sram` and report.md.
std::string report_table(const pb::ReplayReport& r) {
  std::string out;
  out += fmt("replay: %s  config %s  fidelity %s  frames %u:%u\n", r.trace().c_str(), r.config_name().c_str(),
             r.fidelity().c_str(), r.frame_first(), r.frame_first() + r.frame_count());
  out += header();
  for (const pb::FrameStats& f : r.frames()) out += row(std::to_string(f.frame()).c_str(), f);
  out += row("total", r.totals());
  const pb::FrameStats& t = r.totals();
  if (t.cycles() > 0) {
    const pb::StallCycles& c = t.stall_cycles();
    const double k = 100.0 / double(t.cycles());
    out += "stalls (% of cycles):";
    for (const StallCause& sc : kStallCauses)
      out += fmt("%sstall.%s %.1f%%", &sc == &kStallCauses[0] ? " " : "  ", sc.name, double(sc.of(c)) * k);
    out += fmt("; rdram_bytes %.1f MiB; fps %.2f\n", double(t.rdram_bytes()) / (1 << 20), t.fps());
  }
  const pb::SramCost& s = r.sram();
  const double kib = 8.0 * 1024;  // bits per KiB
  out += fmt("sram: cache %.1f KiB (bank %llu voxels total, %llu per unit) + mapper %.1f KiB (%llu entries x %u "
             "bits) = %.1f KiB\n",
             s.cache_bits() / kib, u(s.bank_voxels_total()), u(s.bank_voxels_per_unit()), s.mapper_bits() / kib,
             u(s.mapper_entries()), s.mapper_entry_bits(), s.total_bits() / kib);
  if (r.has_image()) {
    const pb::ImageReport& im = r.image();
    if (im.identical())
      out += fmt("image: identical to the reference (%llu pixels)\n", u(im.pixels()));
    else
      out += fmt("image: psnr_db %s  max_abs_error %.6g of full scale  differing_pixels %llu of %llu\n",
                 im.has_psnr_db() ? fmt("%.2f", im.psnr_db()).c_str() : "inf (only -0/+0 differ)",
                 im.max_abs_error(), u(im.differing_pixels()), u(im.pixels()));
  }
  for (const pb::HazardEvent& h : r.hazard_log())
    out += fmt("hazard: frame %u slice %u sub-cube %llu bank %u slot %u held %lld\n", h.frame(), h.slice(),
               u(h.subcube()), h.bank(), h.slot(), h.found() == UINT64_MAX ? -1LL : (long long)h.found());
  if (r.hazards_not_logged() > 0)
    out += fmt("hazard: ... and %llu more (not logged; totals.hazards counts all)\n", u(r.hazards_not_logged()));
  out += fmt("replay speed: %.3g samples/s, %.3f s wall, %u threads\n", r.replay_speed().samples_per_second(),
             r.replay_speed().wall_seconds(), r.replay_speed().threads());
  return out;
}

void fill_defaults(google::protobuf::Message* msg) {
  using google::protobuf::FieldDescriptor;
  const google::protobuf::Descriptor* d = msg->GetDescriptor();
  const google::protobuf::Reflection* rf = msg->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) continue;
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      fill_defaults(rf->MutableMessage(msg, f));
      continue;
    }
    if (!f->has_presence() || rf->HasField(*msg, f)) continue;
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_INT32: rf->SetInt32(msg, f, f->default_value_int32()); break;
      case FieldDescriptor::CPPTYPE_INT64: rf->SetInt64(msg, f, f->default_value_int64()); break;
      case FieldDescriptor::CPPTYPE_UINT32: rf->SetUInt32(msg, f, f->default_value_uint32()); break;
      case FieldDescriptor::CPPTYPE_UINT64: rf->SetUInt64(msg, f, f->default_value_uint64()); break;
      case FieldDescriptor::CPPTYPE_DOUBLE: rf->SetDouble(msg, f, f->default_value_double()); break;
      case FieldDescriptor::CPPTYPE_FLOAT: rf->SetFloat(msg, f, f->default_value_float()); break;
      case FieldDescriptor::CPPTYPE_BOOL: rf->SetBool(msg, f, f->default_value_bool()); break;
      case FieldDescriptor::CPPTYPE_ENUM: rf->SetEnum(msg, f, f->default_value_enum()); break;
      case FieldDescriptor::CPPTYPE_STRING: rf->SetString(msg, f, f->default_value_string()); break;
      default: break;
    }
  }
}

}  // namespace volmem::replay
