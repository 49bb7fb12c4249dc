#include "sram.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "bank_bound.h"
#include "format_util.h"
#include "json_io.h"
#include "output_file.h"
#include "json_writer.h"
#include "plot.h"
#include "status.h"

namespace volmem::analysis {

uint32_t ceil_log2(uint64_t v) {
  uint32_t bits = 0;
  while (bits < 64 && (uint64_t(1) << bits) < v) ++bits;
  return bits;
}

SramBreakdown sram_breakdown(uint32_t N, uint32_t n, uint32_t banks, uint64_t bank_voxels) {
  SramBreakdown s;
  const uint64_t n3 = uint64_t(n) * n * n;
  s.bank_voxels = bank_voxels;
  s.slots = bank_voxels / n3;
  s.cache_bits = uint64_t(banks) * bank_voxels * kVoxelBits;
  s.mapper_entries = uint64_t(N) * N * N / n3;
  s.mapper_entry_bits = ceil_log2(banks) + ceil_log2(s.slots) + 1;
  s.mapper_bits = s.mapper_entries * s.mapper_entry_bits;
  s.total_bits = s.cache_bits + s.mapper_bits;
  return s;
}

std::vector<SramRow> sram_curve(const SramOptions& o) {
  std::vector<SramRow> rows;
  for (uint32_t n : o.n) {
    if (n < 2 || n % 2 || o.volume_edge % n)
      throw Error("", "--n " + std::to_string(n), "must be even, >= 2 and divide the volume edge");
    SramRow r;
    r.n = n;
    r.analytic = sram_breakdown(o.volume_edge, n, o.banks, analytic_bank_voxels(o.volume_edge, n, 0));
    if (o.simulate) {
      BankBoundOptions bb;
      bb.subcube_edge = n;
      bb.volume_edge = std::min<uint64_t>(o.volume_edge, uint64_t(o.max_subcubes_per_axis) * n);
      bb.fibonacci_directions = o.directions;
      bb.banks = o.banks;
      bb.threads = o.threads;
      BankBoundResult b = find_bank_bound(bb);
      bb.criterion = BankCriterion::kOneBank;
      BankBoundResult one = find_bank_bound(bb);
      r.simulated_valid = true;
      r.simulated_edge = bb.volume_edge;
      r.simulated_ratio = b.ratio;
      r.one_bank_ratio = one.ratio;
      uint64_t n3 = uint64_t(n) * n * n;
      auto at_n = [&](const BankBoundResult& res) {
        return bb.volume_edge == o.volume_edge
                   ? res.bound_voxels
                   : uint64_t(std::ceil(res.ratio * r.analytic.bank_voxels / n3)) * n3;  // whole sub-cubes
      };
      r.simulated = sram_breakdown(o.volume_edge, n, o.banks, at_n(b));
      r.one_bank = sram_breakdown(o.volume_edge, n, o.banks, at_n(one));
    }
    rows.push_back(r);
  }
  return rows;
}

size_t sram_minimum(const std::vector<SramRow>& rows, bool simulated) {
  size_t best = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    uint64_t t = simulated ? rows[i].simulated.total_bits : rows[i].analytic.total_bits;
    uint64_t b = simulated ? rows[best].simulated.total_bits : rows[best].analytic.total_bits;
    if (t < b) best = i;
  }
  return best;
}

size_t sram_minimum_one_bank(const std::vector<SramRow>& rows) {
  size_t best = 0;
  for (size_t i = 0; i < rows.size(); ++i)
    if (rows[i].one_bank.total_bits < rows[best].one_bank.total_bits) best = i;
  return best;
}

double bank_in_n2n(uint32_t N, uint32_t n, uint64_t bank_voxels) {
  return double(bank_voxels) / (double(N) * N * n);
}

namespace {
std::string kbytes(uint64_t bits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f", double(bits) / 8 / 1024);
  return buf;
}
}  // namespace

std::string format_sram_text(const SramOptions& o, const std::vector<SramRow>& rows) {
  TextTable t;
  t.header = {"n", "bank voxels (8 units)", "per unit", "slots", "cache KiB", "mapper entries", "entry bits",
              "mapper KiB", "total KiB"};
  if (o.simulate)
    for (const char* h : {"sim bank voxels", "sim/analytic", "sim total KiB", "1-bank voxels", "1-bank/analytic",
                          "1-bank total KiB"})
      t.header.push_back(h);
  size_t min_a = sram_minimum(rows, false), min_s = o.simulate ? sram_minimum(rows, true) : 0;
  size_t min_1 = o.simulate ? sram_minimum_one_bank(rows) : 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const SramRow& r = rows[i];
    const SramBreakdown& a = r.analytic;
    std::vector<std::string> row = {std::to_string(r.n), format_number(a.bank_voxels), format_number(a.bank_voxels / 8),
                                    format_number(a.slots), kbytes(a.cache_bits), format_number(a.mapper_entries),
                                    std::to_string(a.mapper_entry_bits), kbytes(a.mapper_bits),
                                    kbytes(a.total_bits) + (i == min_a ? " <- min" : "")};
    if (o.simulate)
      for (const std::string& s : {format_number(r.simulated.bank_voxels), format_number(r.simulated_ratio, 3),
                                   kbytes(r.simulated.total_bits) + (i == min_s ? " <- min" : ""),
                                   format_number(r.one_bank.bank_voxels), format_number(r.one_bank_ratio, 3),
                                   kbytes(r.one_bank.total_bits) + (i == min_1 ? " <- min" : "")})
        row.push_back(s);
    t.rows.push_back(row);
  }
  std::string s = "SRAM cost, N=" + std::to_string(o.volume_edge) + ", B=" + std::to_string(o.banks) +
                  " banks, 16-bit voxels; n in object voxels (DESIGN §2.2), bank sizes over all 8 units\n"
                  "cache = B x bank x 16 bits; mapper = N^3/n^3 x (ceil(log2 B) + ceil(log2 slots) + 1) bits\n" +
                  (o.simulate ? "sim = bank-bound, criterion two-banks (every slice's sub-cubes in at most two banks, banks close "
                                "when full); 1-bank = criterion one-bank (every slice's whole Need set in one bank)\n"
                              : "") +
                  "\n" + t.to_text();
  s += "minimum (analytic bank N^2*4n): n=" + std::to_string(rows[min_a].n) + ", " + kbytes(rows[min_a].analytic.total_bits) + " KiB\n";
  if (o.simulate) {
    s += "minimum (simulated bank-bound): n=" + std::to_string(rows[min_s].n) + ", " + kbytes(rows[min_s].simulated.total_bits) + " KiB\n";
    s += "minimum (one-bank bound): n=" + std::to_string(rows[min_1].n) + ", " + kbytes(rows[min_1].one_bank.total_bits) + " KiB\n";
    s += "bank in units of N^2*n voxels (analytic N^2*4n = 4):";
    for (const SramRow& r : rows)
      s += " n=" + std::to_string(r.n) + ": one-bank " +
           format_number(bank_in_n2n(o.volume_edge, r.n, r.one_bank.bank_voxels), 3) + ", two-banks " +
           format_number(bank_in_n2n(o.volume_edge, r.n, r.simulated.bank_voxels), 3) + ";";
    s.back() = '\n';
    for (const SramRow& r : rows)
      if (r.simulated_edge != o.volume_edge) {
        s += "note: bank-bound simulated at a smaller edge where N/n > " + std::to_string(o.max_subcubes_per_axis) +
             " (n=" + std::to_string(r.n) + " at N=" + std::to_string(r.simulated_edge) +
             "); its ratio to N^2*4n is applied at N\n";
      }
  }
  return s;
}

std::string sram_csv(const std::vector<SramRow>& rows) {
  TextTable t;
  t.header = {"n", "bank_voxels", "slots", "cache_bits", "mapper_entries", "mapper_entry_bits", "mapper_bits",
              "total_bits", "sim_edge", "sim_bank_voxels", "sim_cache_bits", "sim_mapper_bits", "sim_total_bits",
              "one_bank_voxels", "one_bank_cache_bits", "one_bank_mapper_bits", "one_bank_total_bits"};
  for (const SramRow& r : rows) {
    const SramBreakdown& a = r.analytic;
    const SramBreakdown& s = r.simulated;
    auto f = [](uint64_t v) { return format_number(double(v)); };
    std::vector<std::string> row = {std::to_string(r.n), f(a.bank_voxels), f(a.slots), f(a.cache_bits), f(a.mapper_entries),
                                    std::to_string(a.mapper_entry_bits), f(a.mapper_bits), f(a.total_bits)};
    if (r.simulated_valid) {
      for (uint64_t v : {uint64_t(r.simulated_edge), s.bank_voxels, s.cache_bits, s.mapper_bits, s.total_bits,
                         r.one_bank.bank_voxels, r.one_bank.cache_bits, r.one_bank.mapper_bits, r.one_bank.total_bits})
        row.push_back(f(v));
    } else {
      for (int i = 0; i < 9; ++i) row.push_back("");
    }
    t.rows.push_back(row);
  }
  return t.to_csv();
}

std::string sram_json(const SramOptions& o, const std::vector<SramRow>& rows) {
  JsonWriter j;
  auto part = [&j](const char* name, const SramBreakdown& b) {
    j.key(name).begin_object().key("bank_voxels").integer(b.bank_voxels);
    j.key("bank_voxels_per_unit").integer(b.bank_voxels / 8).key("slots").integer(b.slots);
    j.key("cache_bits").integer(b.cache_bits).key("mapper_entries").integer(b.mapper_entries);
    j.key("mapper_entry_bits").integer(b.mapper_entry_bits).key("mapper_bits").integer(b.mapper_bits);
    j.key("total_bits").integer(b.total_bits).end_object();
  };
  j.begin_object();
  j.line(2).key("volume_edge").integer(o.volume_edge);
  j.line(2).key("banks").integer(o.banks);
  j.line(2).key("convention").string("n in object voxels; bank sizes in voxels over all 8 units; 16-bit voxels");
  j.line(2).key("min_n_analytic").integer(rows[sram_minimum(rows, false)].n);
  if (o.simulate) {
    j.line(2).key("min_n_simulated").integer(rows[sram_minimum(rows, true)].n);
    j.line(2).key("min_n_one_bank").integer(rows[sram_minimum_one_bank(rows)].n);
    j.line(2).key("simulated_criterion").string("two-banks").key("fill_rule").string("BANK_SPACE");
  }
  j.line(2).key("rows").begin_array();
  for (const SramRow& r : rows) {
    j.line(4).begin_object().key("n").integer(r.n);
    part("analytic", r.analytic);
    if (r.simulated_valid) {
      part("simulated", r.simulated);
      j.key("simulated_edge").integer(r.simulated_edge).key("simulated_ratio").number(r.simulated_ratio, 6);
      part("one_bank", r.one_bank);
      j.key("one_bank_ratio").number(r.one_bank_ratio, 6).key("bank_in_N2n").begin_object();
      j.key("analytic").number(bank_in_n2n(o.volume_edge, r.n, r.analytic.bank_voxels), 6);
      j.key("two_banks").number(bank_in_n2n(o.volume_edge, r.n, r.simulated.bank_voxels), 6);
      j.key("one_bank").number(bank_in_n2n(o.volume_edge, r.n, r.one_bank.bank_voxels), 6).end_object();
    }
    j.end_object();
  }
  j.line(2).end_array().line(0).end_object();
  return j.text() + "\n";
}

namespace {
// A circled point with a caption to its right, `dy` character rows above (positive) or below it: where a
// curve has its minimum, so that each curve's best n is marked, not only the analytic one. The totals
// usually lie analytic > one bank > two banks, so captions at +1, 0, -1 do not overlap when the
// minima share an n.
std::string minimum_label(int tag, const std::string& text, uint32_t n, uint64_t bits, int dy) {
  return "set label " + std::to_string(tag) + " '" + text + "' at " + std::to_string(n) + "," +
         format_number(double(bits) / 8192) + " point pt 6 ps 3 offset 2," + std::to_string(dy) + " left\n";
}
}  // namespace

std::string sram_gnuplot_script(const SramOptions& o, const std::vector<SramRow>& rows) {
  size_t ma = sram_minimum(rows, false);
  std::string xtics;  // one tick per n of the curve, whichever were asked for
  for (const SramRow& r : rows) xtics += (xtics.empty() ? "" : ",") + std::to_string(r.n);
  std::string gp = gnuplot_preamble("sram.png") +
                   "set title 'SRAM cost against sub-cube edge n (N=" + std::to_string(o.volume_edge) +
                   ", B=" + std::to_string(o.banks) + ")'\n"
                   "set xlabel 'sub-cube edge n (object voxels)'\nset ylabel 'SRAM (KiB)'\n"
                   "set logscale xy 2\nset xtics (" + xtics + ")\n" +
                   minimum_label(1, "minimum (analytic)", rows[ma].n, rows[ma].analytic.total_bits, 1) +
                   (o.simulate ? minimum_label(2, "minimum (two banks)", rows[sram_minimum(rows, true)].n,
                                               rows[sram_minimum(rows, true)].simulated.total_bits, -1) +
                                     minimum_label(3, "minimum (one bank)", rows[sram_minimum_one_bank(rows)].n,
                                                   rows[sram_minimum_one_bank(rows)].one_bank.total_bits, 0)
                               : std::string()) +
                   "plot 'sram.csv' skip 1 using 1:($4/8192) with linespoints lw 2 title 'cache banks (analytic N^2·4n)', "
                   "'' skip 1 using 1:($7/8192) with linespoints lw 2 title 'mapping table (analytic)', "
                   "'' skip 1 using 1:($8/8192) with linespoints lw 3 title 'total (analytic)'";
  if (o.simulate)
    gp += ", '' skip 1 using 1:($13/8192) with linespoints lw 3 dt 2 title 'total (simulated bank-bound, two banks)'"
          ", '' skip 1 using 1:($17/8192) with linespoints lw 3 dt 3 title 'total (one-bank bound)'";
  return gp + "\n";
}

bool write_sram_files(const std::string& out, const SramOptions& o, const std::vector<SramRow>& rows,
                      const std::string& text) {
  namespace fs = std::filesystem;
  create_output_directory(out);
  // Files are named by the directory as the user gave it (messages) and, inside the generated
  // files, relative to that directory: sram.gp names sram.csv and sram.png and gnuplot runs in
  // the directory, so the output reads the same wherever it was made and can be moved.
  const fs::path dir = out;
  write_file_atomically((dir / "sram.txt").string(), text);
  write_file_atomically((dir / "sram.csv").string(), sram_csv(rows));
  write_file_atomically((dir / "sram.json").string(), sram_json(o, rows));
  // gnuplot runs in the directory and its PNG is installed through output_file.h like every other output
  return run_gnuplot((dir / "sram.gp").string(), sram_gnuplot_script(o, rows), dir.string());
}

}  // namespace volmem::analysis
