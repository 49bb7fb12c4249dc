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

std::string row(const char* label, const pb::FrameStats& s) {
  std::string out = fmt("%-6s %12llu %12llu %12llu %9.3f", label, u(s.samples()), u(s.cycles()),
                        u(s.ideal_cycles()), s.fps());
  for (const StallCause& c : kStallCauses) out += fmt(" %10llu", u(c.of(s.stall_cycles())));
  return out + fmt(" %8llu %9llu %12llu %10llu\n", u(s.hazards()), u(s.subcube_fills()), u(s.main_cache_reads()),
                   u(s.post_cache_hits()));
}
}  // namespace

std::string report_table(const pb::ReplayReport& r) {
  std::string out;
  out += fmt("replay: %s  config %s  fidelity %s  frames %u..%u\n", r.trace().c_str(), r.config_name().c_str(),
             r.fidelity().c_str(), r.frame_first(), r.frame_first() + r.frame_count());
  out += fmt("%-6s %12s %12s %12s %9s", "frame", "samples", "cycles", "ideal", "fps");
  for (const StallCause& c : kStallCauses) out += fmt(" %10s", c.column);
  out += fmt(" %8s %9s %12s %10s\n", "hazards", "fills", "cache_reads", "pc_hits");
  for (const pb::FrameStats& f : r.frames()) out += row(std::to_string(f.frame()).c_str(), f);
  out += row("total", r.totals());
  const pb::FrameStats& t = r.totals();
  if (t.cycles() > 0) {
    const pb::StallCycles& c = t.stall_cycles();
    const double k = 100.0 / double(t.cycles());
    out += "stalls:";
    for (const StallCause& sc : kStallCauses)
      out += fmt("%s%s %.1f%%", &sc == &kStallCauses[0] ? " " : "  ", sc.name, double(sc.of(c)) * k);
    out += fmt(" of cycles; rdram %.1f MB; %.2f fps\n", double(t.rdram_bytes()) / 1e6, t.fps());
  }
  const pb::SramCost& s = r.sram();
  out += fmt("sram: cache %.1f Kbit (bank %llu voxels total, %llu per unit) + mapper %.1f Kbit (%llu entries x %u "
             "bits) = %.1f Kbit\n",
             s.cache_bits() / 1024.0, u(s.bank_voxels_total()), u(s.bank_voxels_per_unit()), s.mapper_bits() / 1024.0,
             u(s.mapper_entries()), s.mapper_entry_bits(), s.total_bits() / 1024.0);
  if (r.has_image()) {
    const pb::ImageReport& im = r.image();
    if (im.identical())
      out += fmt("image: identical to the reference (%llu pixels)\n", u(im.pixels()));
    else
      out += fmt("image: PSNR %s  max abs error %.6g of full scale  differing pixels %llu of %llu\n",
                 im.has_psnr_db() ? fmt("%.2f dB", im.psnr_db()).c_str() : "inf (only -0/+0 differ)",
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
