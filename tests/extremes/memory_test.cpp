// Memory-model extremes (issue 7 item 4): n = 2 and n = 32, 2 and 16 banks, RDRAM latency 0 and very
// large, bandwidth barely sufficient and far too low, frames longer than 2^32 cycles, and configurations
// that must be refused. Every case either runs with the replay invariants holding (check_report) or is
// refused by config validation with an error naming the field.
#include <cmath>
#include <map>
#include <set>

#include "extremes_util.h"
#include "replay.h"

namespace extremes {
namespace {

namespace vr = volmem::replay;

// Traces recorded once for the whole suite, keyed by sub-cube edge.
class Traces {
 public:
  static Traces& get() {
    static Traces t;
    return t;
  }
  const std::string& path(uint32_t n) {
    auto it = paths_.find(n);
    if (it != paths_.end()) return it->second;
    vt::RecordRequest r = request(n == 32 ? "marschner-lobb:size=64" : "marschner-lobb:size=32", 32, 32);
    r.path_spec = "orbit:frames=2,elevation=25";
    r.subcube_edge = n;
    r.out = dir_.file("n" + std::to_string(n) + ".trace");
    vt::run_recording(r);
    return paths_[n] = r.out;
  }

 private:
  TempDir dir_;
  std::map<uint32_t, std::string> paths_;
};

uint64_t stall_sum(const pb::StallCycles& s) {
  return s.demand_miss() + s.bank_wait() + s.write_block() + s.bandwidth() + s.port_contention();
}

// Cycles of one fill on an idle channel, in double so that a config whose timings do not fit 64 bits
// shows up as a broken lower bound instead of wrapping.
double one_fill_cycles(const pb::MemoryConfig& c) {
  const double clock = c.clock_mhz();
  const uint64_t half = c.subcube_edge() / 2, g = c.rdram().transfer_granule_bytes();
  const double bytes = double((half * half * half * 2 + g - 1) / g * g);
  const double latency_ns = c.rdram().row_hit_ns() > 0 ? c.rdram().row_hit_ns() : c.rdram().request_latency_ns();
  return std::ceil(latency_ns * clock / 1000 - 1e-9) + std::ceil(c.rdram().sram_write_ns() * clock / 1000 - 1e-9) +
         std::max(1.0, std::ceil(bytes * clock / c.rdram().sustained_bandwidth_mbs() - 1e-9));
}

// The replay invariants of DESIGN §4 / MODEL.md, checked against the trace itself.
void check_report(const pb::ReplayReport& rep, const pb::MemoryConfig& cfg, const std::string& trace_path,
                  bool expect_hazard_free) {
  volmem::TraceReader reader(trace_path);
  const uint32_t P = cfg.pipelines();
  const uint64_t half = cfg.subcube_edge() / 2, g = cfg.rdram().transfer_granule_bytes();
  const uint64_t fill_bytes = (half * half * half * 2 + g - 1) / g * g * 8;
  ASSERT_EQ(uint32_t(rep.frames_size()), reader.frame_count());
  uint64_t cycles = 0, samples = 0, stalls = 0, hazards = 0, fills = 0;
  double seconds = 0;
  for (int f = 0; f < rep.frames_size(); ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const pb::FrameStats& s = rep.frames(f);
    const volmem::FrameTrace t = reader.read_frame(uint32_t(f), {});
    // Independent ideal: whole slices are the work units, each cut into P chunks.
    std::map<uint32_t, uint64_t> per_slice;
    std::set<uint64_t> touched;
    for (const auto& r : t.rows) per_slice[r.slice] += r.sample_count;
    for (const auto& x : t.touches) touched.insert(x.id);
    uint64_t ideal = 0;
    for (const auto& [slice, n_w] : per_slice) ideal += (n_w + P - 1) / P;
    EXPECT_EQ(s.samples(), t.info.sample_count());
    if (cfg.segment_rows() == 0) {
      EXPECT_EQ(s.ideal_cycles(), ideal);
    }
    EXPECT_GE(s.cycles(), s.ideal_cycles());
    EXPECT_LE(stall_sum(s.stall_cycles()), s.cycles());
    if (P == 1) {
      EXPECT_EQ(s.cycles(), s.ideal_cycles() + stall_sum(s.stall_cycles()));
    }
    EXPECT_GE(s.cycles() * cfg.read_ports_per_unit(), s.max_unit_reads());
    EXPECT_EQ(s.subcubes_touched(), touched.size());
    EXPECT_GE(s.subcube_fills(), s.subcubes_touched());
    EXPECT_EQ(s.rdram_bytes(), s.subcube_fills() * fill_bytes);
    if (expect_hazard_free) {
      EXPECT_EQ(s.hazards(), 0u);
    }
    if (s.subcube_fills() > 0) {
      EXPECT_GE(double(s.cycles()), one_fill_cycles(cfg)) << "a frame finished faster than one fill";
    }
    const double expect_seconds = double(s.cycles()) / (cfg.clock_mhz() * 1e6);
    EXPECT_NEAR(s.frame_seconds(), expect_seconds, 1e-12 * expect_seconds + 1e-300);
    EXPECT_TRUE(std::isfinite(s.fps()));
    cycles += s.cycles();
    samples += s.samples();
    stalls += stall_sum(s.stall_cycles());
    hazards += s.hazards();
    fills += s.subcube_fills();
    seconds += s.frame_seconds();
  }
  EXPECT_EQ(rep.totals().cycles(), cycles) << "totals do not add up (a narrow counter wrapped?)";
  EXPECT_EQ(rep.totals().samples(), samples);
  EXPECT_EQ(stall_sum(rep.totals().stall_cycles()), stalls);
  EXPECT_EQ(rep.totals().hazards(), hazards);
  EXPECT_EQ(rep.totals().subcube_fills(), fills);
  if (seconds > 0) {
    EXPECT_NEAR(rep.totals().fps(), rep.frames_size() / seconds, 1e-9 * rep.totals().fps());
  }
}

struct MemoryCase {
  std::string name;
  uint32_t n = 4;
  std::vector<std::string> overrides;
  std::string refused_field;    // non-empty: validation must refuse, naming this field
  bool hazard_free = true;
  uint64_t min_cycles = 0;      // lower bound on total cycles (e.g. beyond 2^32)
};
void PrintTo(const MemoryCase& c, std::ostream* os) { *os << c.name; }

MemoryCase runs(std::string name, uint32_t n, std::vector<std::string> ov, uint64_t min_cycles = 0) {
  MemoryCase c;
  c.name = std::move(name);
  c.n = n;
  c.overrides = std::move(ov);
  c.min_cycles = min_cycles;
  return c;
}
MemoryCase refused(std::string name, uint32_t n, std::vector<std::string> ov, std::string field) {
  MemoryCase c = runs(std::move(name), n, std::move(ov));
  c.refused_field = std::move(field);
  return c;
}
MemoryCase hazardous(std::string name, uint32_t n, std::vector<std::string> ov) {
  MemoryCase c = runs(std::move(name), n, std::move(ov));
  c.hazard_free = false;
  return c;
}

pb::ReplayReport replay(const std::string& trace, const pb::MemoryConfig& cfg,
                        vr::Fidelity fidelity = vr::Fidelity::kTiming) {
  volmem::TraceReader reader(trace);
  vr::ReplayOptions opt;
  opt.fidelity = fidelity;
  opt.threads = 1;
  return vr::run_replay(reader, cfg, opt);
}

class MemoryExtremes : public ::testing::TestWithParam<MemoryCase> {};
TEST_P(MemoryExtremes, RunsWithInvariantsOrIsRefused) {
  const MemoryCase& mc = GetParam();
  std::vector<std::string> ov = {"subcube_edge=" + std::to_string(mc.n)};
  ov.insert(ov.end(), mc.overrides.begin(), mc.overrides.end());
  if (!mc.refused_field.empty()) {
    try {
      vr::load_memory_config(memory_config("paper"), ov);
      ADD_FAILURE() << "accepted a config that must be refused";
    } catch (const volmem::Error& e) {
      EXPECT_NE(std::string(e.what()).find(mc.refused_field), std::string::npos)
          << "the error does not name the field: " << e.what();
    }
    return;
  }
  pb::MemoryConfig cfg;
  try {
    cfg = vr::load_memory_config(memory_config("paper"), ov);
  } catch (const volmem::Error& e) {
    FAIL() << "refused a valid config: " << e.what();
  }
  const std::string& trace = Traces::get().path(mc.n);
  const pb::ReplayReport rep = replay(trace, cfg);
  check_report(rep, cfg, trace, mc.hazard_free);
  EXPECT_GE(rep.totals().cycles(), mc.min_cycles);
  // The sub-cube level runs the same bank/RDRAM model without the voxel stream: same invariants.
  const pb::ReplayReport sub = replay(trace, cfg, vr::Fidelity::kSubcube);
  EXPECT_EQ(sub.totals().subcubes_touched(), rep.totals().subcubes_touched());
  EXPECT_GE(sub.totals().cycles(), sub.totals().ideal_cycles());
  EXPECT_LE(stall_sum(sub.totals().stall_cycles()), sub.totals().cycles());
}

const uint64_t k2to32 = uint64_t{1} << 32;

INSTANTIATE_TEST_SUITE_P(
    Extremes, MemoryExtremes,
    ::testing::Values(
        runs("paper", 4, {}),
        runs("n2", 2, {}),
        runs("n32", 32, {}),
        runs("n2_one_pipeline", 2, {"pipelines=1"}),
        runs("n32_one_pipeline_no_postcache", 32, {"pipelines=1", "post_cache.entries=0"}),
        runs("banks2", 4, {"cache.banks=2"}),
        runs("banks16", 4, {"cache.banks=16"}),
        runs("banks2_n2", 2, {"cache.banks=2"}),
        runs("banks16_n32", 32, {"cache.banks=16"}),
        runs("latency0", 4, {"rdram.request_latency_ns=0", "rdram.sram_write_ns=0"}),
        runs("latency_1ms", 4, {"rdram.request_latency_ns=1e6"}),
        // 1 s per request: every rotation waits 2e8 cycles, frames run past 2^32 cycles
        runs("latency_1s_beyond_2to32", 4, {"rdram.request_latency_ns=1e9"}, k2to32),
        runs("latency_1s_no_prefetch", 4, {"rdram.request_latency_ns=1e9", "prefetch.mode=NONE"}, k2to32),
        runs("row_buffer_huge_miss", 4, {"rdram.row_hit_ns=1", "rdram.row_miss_ns=1e9"}, k2to32),
        // bandwidth: far too low (1 kB/s: each 32-byte fill takes 32 ms = 6.4e6 cycles) and 1 B/s
        runs("bandwidth_1kBps", 4, {"rdram.peak_bandwidth_mbs=0.001", "rdram.sustained_bandwidth_mbs=0.001"}, k2to32),
        runs("bandwidth_10Bps_n32", 32, {"rdram.peak_bandwidth_mbs=1e-5", "rdram.sustained_bandwidth_mbs=1e-5"}, k2to32),
        runs("bandwidth_low_blocking", 4, {"cache.blocking=true", "rdram.peak_bandwidth_mbs=0.001", "rdram.sustained_bandwidth_mbs=0.001"}, k2to32),
        runs("bandwidth_huge", 4, {"rdram.peak_bandwidth_mbs=1e12", "rdram.sustained_bandwidth_mbs=1e12"}),
        runs("one_outstanding_request", 4, {"rdram.outstanding_requests=1"}),
        runs("many_outstanding_requests", 4, {"rdram.outstanding_requests=4000000000"}),
        runs("segments_16_rows", 4, {"segment_rows=16"}),
        runs("segments_1_row_banks_sized_for_slices", 4, {"segment_rows=1", "cache.bank_size_voxels=65536"}),
        // The analytic segment bound 3n*N*S_z (DESIGN §2.4), the default bank size with segments, is too
        // small for S_z below about 2n rows: the replay correctly counts hazards, so "correctly sized"
        // does not hold for the default. Finding F3.
        // The default segment bound counts at least 2n rows (replay/config.cpp), so one-row segments
        // are correctly sized (finding F3).
        runs("segments_1_row_default_bound", 4, {"segment_rows=1"}),
        runs("segments_3_rows_default_bound", 4, {"segment_rows=3"}),
        runs("pipelines_64", 4, {"pipelines=64"}),
        runs("lookahead_0", 4, {"prefetch.lead=FIXED_UNITS", "prefetch.lookahead_slices=0"}),
        runs("lookahead_huge", 4, {"prefetch.lead=FIXED_UNITS", "prefetch.lookahead_slices=1000000"}),
        runs("miss_restart_1us", 4, {"prefetch.miss_restart_ns=1000"}),
        runs("sram_write_slow", 4, {"cache.blocking=true", "cache.sram_write_voxels_per_cycle=0.01"}),
        refused("lookahead_without_fixed_lead", 4, {"prefetch.lookahead_slices=3"}, "prefetch.lookahead_slices"),
        refused("miss_restart_negative", 4, {"prefetch.miss_restart_ns=-1"}, "prefetch.miss_restart_ns"),
        refused("sram_write_rate_zero", 4, {"cache.sram_write_voxels_per_cycle=0"}, "cache.sram_write_voxels_per_cycle"),
        runs("clock_1MHz", 4, {"clock_mhz=1"}),
        runs("clock_1THz", 4, {"clock_mhz=1e6"}),
        // Undersized banks run, but the model must see the hazards (checked further in Hazards below).
        hazardous("one_slot_banks", 4, {"cache.bank_size_voxels=64"}),
        // Refused by validation, naming the field.
        refused("n_odd", 3, {}, "subcube_edge"),
        refused("n_zero", 0, {}, "subcube_edge"),
        refused("n_huge", 4, {"subcube_edge=1024"}, "subcube_edge"),
        refused("banks1", 4, {"cache.banks=1"}, "cache.banks"),
        refused("banks0", 4, {"cache.banks=0"}, "cache.banks"),
        refused("bank_smaller_than_subcube", 4, {"cache.bank_size_voxels=63"}, "cache.bank_size_voxels"),
        refused("clock0", 4, {"clock_mhz=0"}, "clock_mhz"),
        refused("clock_negative", 4, {"clock_mhz=-200"}, "clock_mhz"),
        refused("latency_negative", 4, {"rdram.request_latency_ns=-5"}, "request_latency_ns"),
        refused("bandwidth0", 4, {"rdram.sustained_bandwidth_mbs=0"}, "sustained_bandwidth_mbs"),
        refused("sustained_above_peak", 4, {"rdram.sustained_bandwidth_mbs=600"}, "sustained_bandwidth_mbs"),
        refused("granule0", 4, {"rdram.transfer_granule_bytes=0"}, "transfer_granule_bytes"),
        refused("outstanding0", 4, {"rdram.outstanding_requests=0"}, "outstanding_requests"),
        refused("pipelines0", 4, {"pipelines=0"}, "pipelines"),
        refused("ports0", 4, {"read_ports_per_unit=0"}, "read_ports_per_unit"),
        refused("units4", 4, {"unit_count=4"}, "unit_count"),
        refused("row_hit_without_miss", 4, {"rdram.row_hit_ns=10"}, "row_miss_ns"),
        // Times that cannot be counted in 64-bit cycles must be refused, not wrap.
        refused("latency_1e300", 4, {"rdram.request_latency_ns=1e300"}, "request_latency_ns"),
        refused("sram_write_1e300", 4, {"rdram.sram_write_ns=1e300"}, "sram_write_ns"),
        refused("row_miss_1e300", 4, {"rdram.row_hit_ns=1", "rdram.row_miss_ns=1e300"}, "row_miss_ns"),
        refused("bandwidth_1em300", 4, {"rdram.sustained_bandwidth_mbs=1e-300"}, "sustained_bandwidth_mbs"),
        refused("bandwidth_0_1Bps_n32", 32, {"rdram.peak_bandwidth_mbs=1e-7", "rdram.sustained_bandwidth_mbs=1e-7"}, "sustained_bandwidth_mbs"),
        refused("latency_1e300_slow_clock", 4, {"clock_mhz=1", "rdram.request_latency_ns=1e300"}, "request_latency_ns")),
    [](const auto& info) { return info.param.name; });

// Cycles must grow with latency and shrink with bandwidth (same trace, same config otherwise).
TEST(MemoryMonotone, CyclesFollowLatencyAndBandwidth) {
  const std::string& trace = Traces::get().path(4);
  uint64_t prev = 0;
  for (const char* lat : {"0", "120", "1000", "1e5", "1e7"}) {
    const pb::MemoryConfig cfg = vr::load_memory_config(memory_config("paper"), {std::string("rdram.request_latency_ns=") + lat});
    const uint64_t c = replay(trace, cfg).totals().cycles();
    EXPECT_GE(c, prev) << "latency " << lat;
    prev = c;
  }
  prev = UINT64_MAX;
  for (const char* bw : {"0.01", "1", "100", "480", "1e4", "1e9"}) {
    const pb::MemoryConfig cfg = vr::load_memory_config(
        memory_config("paper"), {std::string("rdram.peak_bandwidth_mbs=") + bw, std::string("rdram.sustained_bandwidth_mbs=") + bw});
    const pb::ReplayReport rep = replay(trace, cfg);
    EXPECT_LE(rep.totals().cycles(), prev) << "bandwidth " << bw;
    prev = rep.totals().cycles();
  }
}

// Barely sufficient bandwidth: the bandwidth at which the RDRAM channel just keeps up with the
// renderer's average demand. Far below it the bandwidth stalls dominate; well above it they vanish;
// at it the frame time stays within a small factor of ideal.
TEST(MemoryBandwidth, BarelySufficientVersusFarTooLow) {
  const std::string& trace = Traces::get().path(4);
  const pb::MemoryConfig base = vr::load_memory_config(memory_config("paper"), {});
  const pb::ReplayReport ref = replay(trace, base);
  // Average demand per channel: bytes per unit over the ideal frame time.
  const double bytes_per_unit = double(ref.totals().rdram_bytes()) / 8;
  const double ideal_seconds = double(ref.totals().ideal_cycles()) / (base.clock_mhz() * 1e6);
  const double need_mbs = bytes_per_unit / ideal_seconds / 1e6;
  auto run_at = [&](double mbs) {
    const std::string v = std::to_string(mbs);
    const pb::MemoryConfig cfg = vr::load_memory_config(
        memory_config("paper"), {"rdram.peak_bandwidth_mbs=" + v, "rdram.sustained_bandwidth_mbs=" + v});
    const pb::ReplayReport rep = replay(trace, cfg);
    check_report(rep, cfg, trace, true);
    return rep;
  };
  const pb::ReplayReport barely = run_at(need_mbs * 1.05), low = run_at(need_mbs / 100), high = run_at(need_mbs * 100);
  EXPECT_GT(double(low.totals().stall_cycles().bandwidth()), 0.9 * double(low.totals().cycles()))
      << "at 1% of the demand, bandwidth must dominate the stalls";
  EXPECT_LT(double(barely.totals().cycles()), 3.0 * double(barely.totals().ideal_cycles()));
  EXPECT_LT(high.totals().stall_cycles().bandwidth(), barely.totals().stall_cycles().bandwidth() + 1);
  EXPECT_GT(low.totals().cycles(), 10 * barely.totals().cycles());
}

// Undersized banks: hazards are counted and, at data fidelity, really corrupt the image.
TEST(MemoryHazards, UndersizedBanksCorruptTheImage) {
  const std::string& trace = Traces::get().path(4);
  const pb::MemoryConfig good = vr::load_memory_config(memory_config("paper"), {});
  const pb::MemoryConfig bad = vr::load_memory_config(memory_config("paper"), {"cache.bank_size_voxels=128"});
  const pb::ReplayReport ok = replay(trace, good, vr::Fidelity::kData);
  const pb::ReplayReport broken = replay(trace, bad, vr::Fidelity::kData);
  EXPECT_EQ(ok.totals().hazards(), 0u);
  EXPECT_EQ(ok.image().differing_pixels(), 0u);
  EXPECT_GT(broken.totals().hazards(), 0u);
  EXPECT_GT(broken.image().differing_pixels(), 0u) << "hazards must corrupt the replayed image";
  EXPECT_GT(broken.hazard_log_size(), 0);
}

// A trace recorded with one n replayed with another is refused, naming the sub-cube edge.
TEST(MemoryMismatch, SubcubeEdgeMustMatchTheTrace) {
  const std::string& trace = Traces::get().path(4);
  const pb::MemoryConfig cfg = vr::load_memory_config(memory_config("paper"), {"subcube_edge=8"});
  try {
    replay(trace, cfg);
    ADD_FAILURE() << "replayed a trace with a different sub-cube edge";
  } catch (const volmem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("subcube_edge"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace extremes
