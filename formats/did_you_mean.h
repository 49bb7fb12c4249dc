// "Did you mean" for the tools' error lines: the closest of a list of valid words to a mistyped one
// (options, subcommands, volume kinds, preset names). Edit distance (Levenshtein, adjacent swaps
// counted as one edit), accepted up to a third of the word's length (at least 2), so a typo is
// caught and an unrelated word is not "corrected".
#pragma once
#include <algorithm>
#include <string>
#include <vector>

namespace volmem {

inline size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::vector<size_t>> d(a.size() + 1, std::vector<size_t>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (size_t i = 1; i <= a.size(); ++i)
    for (size_t j = 1; j <= b.size(); ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] != b[j - 1])});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

// The closest candidate within the accepted distance, or "" when none is close enough. A
// candidate that starts with the word (an abbreviation) counts as close.
inline std::string closest_word(const std::string& word, const std::vector<std::string>& candidates) {
  const size_t limit = std::max<size_t>(2, word.size() / 3);
  std::string best;
  size_t best_d = limit + 1;
  for (const std::string& c : candidates) {
    size_t dist = edit_distance(word, c);
    if (word.size() >= 3 && c.compare(0, word.size(), word) == 0) dist = std::min<size_t>(dist, 1);
    if (dist < best_d) best_d = dist, best = c;
  }
  return best;
}

// " (did you mean X?)" or "".
inline std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  const std::string c = closest_word(word, candidates);
  return c.empty() ? "" : " (did you mean " + c + "?)";
}

// "a, b, c" for a "valid: ..." list.
inline std::string join_words(const std::vector<std::string>& words) {
  std::string s;
  for (const std::string& w : words) s += (s.empty() ? "" : ", ") + w;
  return s;
}

}  // namespace volmem
