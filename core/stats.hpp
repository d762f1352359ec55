// The summary of repeated timings that every result reports: median, min and max.
// The machines are shared and noisy, so one run says little and the median of several,
// with its spread, is what a result states.
#pragma once

#include <algorithm>
#include <vector>

namespace bvhlab {

struct MedianMinMax {
  double median = 0.0, min = 0.0, max = 0.0;
};

// Empty input: all zeros. An even count takes the mean of the two middle values.
inline MedianMinMax median_min_max(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return {n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]), v.front(), v.back()};
}

}  // namespace bvhlab
