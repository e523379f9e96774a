#pragma once
// The q-quantile of a sample with linear interpolation between order statistics (q = 0.5: the
// median), for benchmark reports. Header-only; 0 for an empty sample.
#include <algorithm>
#include <vector>

namespace egowam {

inline double percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double pos = q * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

}  // namespace egowam
