// `analysis sram`: the SRAM cost model of DESIGN §2.4 as a function of the sub-cube edge n.
//   cache bits  = B banks x bank size (voxels over all 8 units) x 16 bits
//   mapper bits = N^3/n^3 entries x (ceil(log2 B) + ceil(log2 slots) + 1 valid bit),
//                 slots = bank size / n^3 sub-cubes per bank
// The cache grows with n (bank size ∝ n) and the table shrinks with 1/n^3, so the total has a
// minimum. Bank sizes come from the analytic bound N^2*4n and from the simulated bank-bound.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace volmem::analysis {

inline constexpr uint32_t kVoxelBits = 16;

uint32_t ceil_log2(uint64_t v);  // 0 for v <= 1

struct SramBreakdown {
  uint64_t bank_voxels = 0;       // one bank over all 8 units
  uint64_t slots = 0;             // sub-cubes per bank
  uint64_t cache_bits = 0;
  uint64_t mapper_entries = 0;
  uint32_t mapper_entry_bits = 0;
  uint64_t mapper_bits = 0;
  uint64_t total_bits = 0;
};
SramBreakdown sram_breakdown(uint32_t volume_edge, uint32_t subcube_edge, uint32_t banks, uint64_t bank_voxels);

struct SramRow {
  uint32_t n = 0;
  SramBreakdown analytic;
  bool simulated_valid = false;
  SramBreakdown simulated;     // bank size from bank-bound
  uint32_t simulated_edge = 0; // volume edge the bank-bound ran at (scaled to N when smaller)
  double simulated_ratio = 0;  // simulated / analytic bank size
};

struct SramOptions {
  uint32_t volume_edge = 512;
  std::vector<uint32_t> n = {2, 4, 8, 16, 32};
  uint32_t banks = 3;
  bool simulate = true;
  uint32_t max_subcubes_per_axis = 32;  // the bank-bound runs at edge min(N, this*n) and its ratio to
                                        // the analytic bound is applied at N (keeps n=2 at 512^3 quick)
  uint32_t directions = 0;              // Fibonacci directions for the bank-bound (axes and diagonals always)
  unsigned threads = 0;
};

std::vector<SramRow> sram_curve(const SramOptions& o);
// Index of the row with the smallest total (analytic or simulated bank sizes).
size_t sram_minimum(const std::vector<SramRow>& rows, bool simulated);

std::string format_sram_text(const SramOptions& o, const std::vector<SramRow>& rows);
std::string sram_csv(const std::vector<SramRow>& rows);
std::string sram_json(const SramOptions& o, const std::vector<SramRow>& rows);

}  // namespace volmem::analysis
