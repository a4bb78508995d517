#include "mono_msckf/core/config/option_list.h"

#include <algorithm>

namespace mono_msckf {
namespace {

std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

void failUnknownKeys(ParamReader* r, const std::string& section, const std::vector<std::string>& known_keys) {
  for (const auto& full : r->keysUnder(section)) {
    const std::string key = full.substr(std::min(full.size(), section.size() + 1));
    if (std::find(known_keys.begin(), known_keys.end(), key) != known_keys.end()) continue;
    std::string best;
    std::size_t best_d = std::string::npos;
    for (const auto& k : known_keys) {
      const std::size_t d = editDistance(key, k);
      if (d < best_d) best_d = d, best = k;
    }
    // A suggestion only when it is plausibly a typo of that key.
    const bool close = !best.empty() && best_d <= std::max<std::size_t>(2, key.size() / 4);
    r->fail(full, "is not a known parameter" + (close ? " (did you mean '" + section + "/" + best + "'?)" : std::string()) +
                      "; every key is listed in docs/parameters.md");
  }
}

}  // namespace mono_msckf
