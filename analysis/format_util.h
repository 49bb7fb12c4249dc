// Small text helpers shared by the analysis commands: number formatting, aligned text tables,
// Markdown tables, CSV cells and shell words.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace volmem::analysis {

// Shortest readable form: integers without decimals, others with `digits` significant digits.
std::string format_number(double v, int digits = 6);
std::string format_percent(double pct);  // "+1.25%", "-0.50%", "+inf%", "0%"

// A table of strings: header row plus rows. Rendered as aligned text or as a Markdown table.
struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string to_text() const;
  std::string to_markdown() const;
  std::string to_csv() const;
};

std::string csv_cell(const std::string& s);  // quotes when needed
std::string shell_quote(const std::string& s);  // for sh, quoted when needed

}  // namespace volmem::analysis
