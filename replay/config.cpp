// Memory configuration: loading (text format + --set overrides), validation, SRAM cost and the
// effective bank size (DESIGN §2.2, §2.4).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "did_you_mean.h"
#include "replay.h"
#include "scene.h"
#include "status.h"
#include "text_config.h"

namespace volmem::replay {

const char* fidelity_name(Fidelity f) {
  switch (f) {
    case Fidelity::kData: return "data";
    case Fidelity::kTiming: return "timing";
    case Fidelity::kSubcube: return "subcube";
    case Fidelity::kAnalytic: return "analytic";
  }
  return "?";
}

Fidelity parse_fidelity(const std::string& s) {
  for (Fidelity f : {Fidelity::kData, Fidelity::kTiming, Fidelity::kSubcube, Fidelity::kAnalytic})
    if (s == fidelity_name(f)) return f;
  throw Error("", "--fidelity " + s, "unknown fidelity level (valid: data, timing, subcube, analytic)");
}

std::vector<std::string> memory_preset_names() {
  std::vector<std::string> names = tracegen::embedded_config_names("memory");
  std::sort(names.begin(), names.end());  // by name ("paper" before "paper-1-pipeline"), not by file name
  return names;
}

namespace {

// A --config file that does not exist: the closest .pbtxt beside it (papr.pbtxt -> paper.pbtxt) or the
// closest built-in preset, so a typo is named instead of only "No such file".
void refuse_missing_config_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty() || fs::exists(path, ec)) return;
  const fs::path p(path);
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::vector<std::string> siblings;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().extension() == ".pbtxt") siblings.push_back(it->path().stem().string());
  std::sort(siblings.begin(), siblings.end());
  const std::string stem = p.extension() == ".pbtxt" ? p.stem().string() : p.filename().string();
  std::string hint;
  if (const std::string near = closest_word(stem, siblings); !near.empty())
    hint = " (did you mean " + (p.has_parent_path() ? (p.parent_path() / (near + ".pbtxt")).string() : near + ".pbtxt") + "?)";
  else if (const std::string preset = closest_word(stem, memory_preset_names()); !preset.empty())
    hint = " (did you mean the built-in preset " + preset + "?)";
  throw Error(path, "", "cannot open: No such file or directory" + hint + "; built-in presets: " +
                            join_words(memory_preset_names()));
}

}  // namespace

// The same rule as tracegen's --path: an existing file, or anything that looks like a path, is read
// as a file; a bare name is a built-in preset (configs/memory/NAME.pbtxt, embedded at build time so
// it resolves from any directory, in the build tree and after install).
void read_memory_config(const std::string& spec, pb::MemoryConfig* config) {
  if (std::filesystem::exists(spec) || spec.find('/') != std::string::npos || spec.find(".pbtxt") != std::string::npos) {
    refuse_missing_config_file(spec);
    read_text_config(spec, config);
  } else if (const char* text = tracegen::embedded_config("memory", spec)) {
    parse_text_config(text, "configs/memory/" + spec + ".pbtxt", config);
  } else {
    const std::string near = closest_word(spec, memory_preset_names());
    throw Error(spec, "", "no such memory config file or built-in preset" +
                              (near.empty() ? std::string() : " (did you mean " + near + "?)") +
                              " (presets: " + join_words(memory_preset_names()) + ")");
  }
}

pb::MemoryConfig load_memory_config(const std::string& path, const std::vector<std::string>& overrides) {
  pb::MemoryConfig config;
  read_memory_config(path, &config);
  for (const std::string& o : overrides) apply_override(o, &config);
  validate_memory_config(config, overrides.empty() ? path : path + " (with --set/--set-file overrides)");
  return config;
}

std::vector<std::string> with_set_files(const std::vector<std::string>& set_files, const std::vector<std::string>& sets) {
  std::vector<std::string> all;
  for (const std::string& f : set_files) {
    const pb::MemoryConfig prototype;
    for (std::string& a : read_override_file(f, prototype)) all.push_back(std::move(a));
  }
  all.insert(all.end(), sets.begin(), sets.end());
  return all;
}

namespace {

void require(bool ok, const std::string& source, const std::string& field, const std::string& problem) {
  if (!ok) throw Error(source, "field " + field, problem);
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

void validate_memory_config(const pb::MemoryConfig& c, const std::string& source) {
  require(finite_positive(c.clock_mhz()), source, "clock_mhz", "must be a finite number > 0");
  require(c.clock_mhz() <= 1e6, source, "clock_mhz", "must be <= 1e6 MHz");
  require(c.unit_count() == 8, source, "unit_count",
          "only 8 memory units (parity interleave, DESIGN §2.2) are modelled; got " +
              std::to_string(c.unit_count()));
  const uint32_t n = c.subcube_edge();
  require(n >= 2 && n % 2 == 0, source, "subcube_edge", "must be even and >= 2; got " + std::to_string(n));
  require(n <= 256, source, "subcube_edge", "must be <= 256; got " + std::to_string(n));
  const pb::RdramConfig& r = c.rdram();
  require(std::isfinite(r.request_latency_ns()) && r.request_latency_ns() >= 0, source,
          "rdram.request_latency_ns", "must be a finite number >= 0");
  require(finite_positive(r.peak_bandwidth_mbs()), source, "rdram.peak_bandwidth_mbs", "must be > 0");
  require(finite_positive(r.sustained_bandwidth_mbs()), source, "rdram.sustained_bandwidth_mbs", "must be > 0");
  require(r.sustained_bandwidth_mbs() <= r.peak_bandwidth_mbs(), source, "rdram.sustained_bandwidth_mbs",
          "must not exceed rdram.peak_bandwidth_mbs");
  require(r.transfer_granule_bytes() >= 1, source, "rdram.transfer_granule_bytes", "must be >= 1");
  require(r.outstanding_requests() >= 1, source, "rdram.outstanding_requests", "must be >= 1");
  require(std::isfinite(r.row_hit_ns()) && r.row_hit_ns() >= 0, source, "rdram.row_hit_ns", "must be >= 0");
  require(std::isfinite(r.row_miss_ns()) && r.row_miss_ns() >= 0, source, "rdram.row_miss_ns", "must be >= 0");
  require((r.row_hit_ns() > 0) == (r.row_miss_ns() > 0), source, "rdram.row_miss_ns",
          "row_hit_ns and row_miss_ns must be set together (both 0 = no row-buffer model)");
  require(r.row_bytes() >= 1, source, "rdram.row_bytes", "must be >= 1");
  require(std::isfinite(r.sram_write_ns()) && r.sram_write_ns() >= 0, source, "rdram.sram_write_ns",
          "must be >= 0");
  // Time is counted in 64-bit cycles: a single fill's latency or transfer beyond 2^40 cycles (~1.5 h at
  // 200 MHz) could wrap the frame counters (and overflows the ns -> cycles conversion long before 2^64),
  // so such configs are refused instead of being silently mis-timed.
  constexpr double kMaxFillCycles = 1099511627776.0;  // 2^40
  const std::pair<const char*, double> times[] = {{"rdram.request_latency_ns", r.request_latency_ns()},
                                                  {"rdram.row_hit_ns", r.row_hit_ns()},
                                                  {"rdram.row_miss_ns", r.row_miss_ns()},
                                                  {"rdram.sram_write_ns", r.sram_write_ns()}};
  for (const auto& [field, ns] : times)
    require(ns * c.clock_mhz() / 1000.0 <= kMaxFillCycles, source, field,
            "is more than 2^40 cycles at clock_mhz; a fill cannot be timed in 64-bit cycles");
  const double fill_bytes =
      std::ceil(double(n / 2) * (n / 2) * (n / 2) * 2 / r.transfer_granule_bytes()) * r.transfer_granule_bytes();
  require(fill_bytes * c.clock_mhz() / r.sustained_bandwidth_mbs() <= kMaxFillCycles, source,
          "rdram.sustained_bandwidth_mbs",
          "too low: one fill would take more than 2^40 cycles to transfer, beyond what 64-bit cycles can count");
  const pb::CacheConfig& k = c.cache();
  require(k.banks() >= 2, source, "cache.banks", "must be >= 2 (one writable, at least one readable)");
  require(k.banks() <= 4096, source, "cache.banks", "must be <= 4096");
  const uint64_t n3 = uint64_t(n) * n * n;
  if (k.bank_size_voxels() != 0) {
    require(k.bank_size_voxels() >= n3, source, "cache.bank_size_voxels",
            "a bank must hold at least one sub-cube (" + std::to_string(n3) + " voxels for n = " +
                std::to_string(n) + "); got " + std::to_string(k.bank_size_voxels()));
    require(k.bank_size_voxels() / n3 <= (uint64_t{1} << 31), source, "cache.bank_size_voxels",
            "more than 2^31 sub-cube slots per bank");
  }
  require(k.bank_size_percent_of_bound() <= 100000, source, "cache.bank_size_percent_of_bound",
          "must be in 0..100000");
  require(c.pipelines() >= 1 && c.pipelines() <= 64, source, "pipelines", "must be in 1..64");
  require(c.read_ports_per_unit() >= 1, source, "read_ports_per_unit", "must be >= 1");
  require(c.post_cache().entries() <= 64, source, "post_cache.entries", "must be in 0..64");
  require(c.prefetch().lookahead_slices() <= 1u << 20, source, "prefetch.lookahead_slices",
          "must be <= 2^20");
  require(!c.prefetch().has_lookahead_slices() || c.prefetch().lead() == pb::PrefetchConfig::FIXED_UNITS, source,
          "prefetch.lookahead_slices",
          "applies only with prefetch.lead: FIXED_UNITS (the default lead, BANK_SPACE, runs ahead as far as the "
          "writable bank's free slots allow)");
  require(std::isfinite(c.prefetch().miss_restart_ns()) && c.prefetch().miss_restart_ns() >= 0 &&
              c.prefetch().miss_restart_ns() * c.clock_mhz() / 1000.0 <= kMaxFillCycles,
          source, "prefetch.miss_restart_ns", "must be a finite number >= 0 and at most 2^40 cycles");
  require(std::isfinite(k.sram_write_voxels_per_cycle()) && k.sram_write_voxels_per_cycle() >= 1e-6 &&
              k.sram_write_voxels_per_cycle() <= 1e6,
          source, "cache.sram_write_voxels_per_cycle", "must be a number in [1e-6, 1e6]");
  require(c.segment_rows() <= 1u << 24, source, "segment_rows", "must be <= 2^24");
}

uint32_t effective_segment_rows(uint32_t segment_rows, uint32_t slice_rows) {
  return segment_rows > 0 && slice_rows > 0 && segment_rows >= slice_rows ? 0 : segment_rows;
}

uint64_t effective_bank_size_voxels(const pb::MemoryConfig& config, const uint32_t dims[3], uint32_t slice_rows) {
  if (config.cache().bank_size_voxels() != 0) return config.cache().bank_size_voxels();
  // Analytic bound (DESIGN §2.4): N^2 * 4n for whole slices, 3n * N * S_z for segments; N is the
  // largest volume edge, rounded up to whole sub-cubes. A segment at least as tall as the tallest slice
  // is the whole slice (MODEL.md §1, §4): the slice rule, not 3n * N * S_z, which grows without bound
  // with S_z (segment_rows 100000 on a 128^3 trace asked for a 153,600,000-voxel bank).
  const uint32_t segment_rows_used = effective_segment_rows(config.segment_rows(), slice_rows);
  // Decision: S_z enters the segment bound as at least 2n rows. However few scanlines a segment has,
  // its strip still touches whole sub-cube layers (n voxels tall, plus the interpolation neighbour
  // layer), so 3n * N * S_z undersizes the banks for S_z < 2n: the extremes suite measured hazards at
  // S_z = 1..3 (and at 4 with a supersampled grid) and none from 2n = 8 rows up.
  const uint64_t n = config.subcube_edge();
  uint64_t N = std::max({dims[0], dims[1], dims[2]});
  N = (N + n - 1) / n * n;
  const uint64_t segment_rows = std::max<uint64_t>(segment_rows_used, 2 * n);
  uint64_t v = segment_rows_used > 0 ? 3 * n * N * segment_rows : N * N * 4 * n;
  const uint32_t percent = config.cache().bank_size_percent_of_bound();
  if (percent != 0) v = v * percent / 100;
  const uint64_t n3 = n * n * n;
  return std::max(n3, (v + n3 - 1) / n3 * n3);
}

namespace {
uint32_t bits_for(uint64_t count) {  // bits needed to address `count` distinct values
  uint32_t b = 0;
  while ((uint64_t{1} << b) < count) ++b;
  return b;
}
}  // namespace

pb::SramCost sram_cost(const pb::MemoryConfig& config, const uint32_t dims[3], uint32_t slice_rows) {
  pb::SramCost s;
  const uint64_t n = config.subcube_edge();
  const uint64_t bank = effective_bank_size_voxels(config, dims, slice_rows);
  const uint64_t slots = bank / (n * n * n);
  s.set_bank_voxels_total(bank);
  s.set_bank_voxels_per_unit(bank / 8);
  // 16-bit voxels; all banks of all 8 units = banks x (one bank over 8 units)
  s.set_cache_bits(uint64_t(config.cache().banks()) * bank * 16);
  uint64_t entries = 1;
  for (int a = 0; a < 3; ++a) entries *= (dims[a] + n - 1) / n;
  s.set_mapper_entries(entries);
  const uint32_t entry_bits = bits_for(config.cache().banks()) + bits_for(slots) + 1;
  s.set_mapper_entry_bits(entry_bits);
  s.set_mapper_bits(entries * entry_bits);
  s.set_total_bits(s.cache_bits() + s.mapper_bits());
  s.set_convention(
      "n in object voxels: a sub-cube is n^3 voxels, (n/2)^3 per unit; bank sizes counted over all 8 "
      "units (per unit = total/8), 16-bit voxels");
  return s;
}

}  // namespace volmem::replay
