// `analysis sram`: the SRAM cost model of DESIGN §2.4 as a function of the sub-cube edge n.
//   cache bits  = B banks x bank size (voxels over all 8 units) x 16 bits
//   mapper bits = N^3/n^3 entries x (ceil(log2 B) + ceil(log2 slots) + 1 valid bit),
//                 slots = bank size / n^3 sub-cubes per bank
// The cache grows with n (bank size ∝ n) and the table shrinks with 1/n^3, so the total has a
// minimum. Bank sizes come from the analytic bound N^2*4n and from the simulated bank-bound under
// both of its criteria: two-banks (every slice finds its sub-cubes in two banks; the "simulated"
// columns) and one-bank (every slice's whole Need set fits in one bank, the paper's criterion).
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
  SramBreakdown one_bank;      // bank size from bank-bound --criterion one-bank (valid with simulated_valid)
  double one_bank_ratio = 0;   // one-bank / analytic bank size
};

// A bank size in units of N^2*n voxels (the analytic bound N^2*4n is 4).
double bank_in_n2n(uint32_t volume_edge, uint32_t subcube_edge, uint64_t bank_voxels);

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
size_t sram_minimum_one_bank(const std::vector<SramRow>& rows);  // with the one-bank bank sizes

std::string format_sram_text(const SramOptions& o, const std::vector<SramRow>& rows);
std::string sram_csv(const std::vector<SramRow>& rows);
std::string sram_json(const SramOptions& o, const std::vector<SramRow>& rows);
// The gnuplot script of `sram --out DIR`, run in DIR: it names sram.csv and sram.png relative to it.
std::string sram_gnuplot_script(const SramOptions& o, const std::vector<SramRow>& rows);
// `sram --out DIR`: writes DIR/sram.txt (`text`, the printed table), sram.csv, sram.json and sram.gp, and
// runs gnuplot there for sram.png. Returns whether the plot was made (gnuplot missing or failing: a warning).
bool write_sram_files(const std::string& dir, const SramOptions& o, const std::vector<SramRow>& rows,
                      const std::string& text);

}  // namespace volmem::analysis
