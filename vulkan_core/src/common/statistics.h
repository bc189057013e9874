#pragma once
#include <algorithm>
#include <vector>

namespace wbvh {

// Median of repetition samples (the figure every report quotes).
inline double median(std::vector<double> samples) {
  if (samples.empty()) return 0.0;
  const std::size_t mid = samples.size() / 2;
  std::nth_element(samples.begin(), samples.begin() + mid, samples.end());
  if (samples.size() % 2) return samples[mid];
  return 0.5 * (samples[mid] + *std::max_element(samples.begin(), samples.begin() + mid));
}

}  // namespace wbvh
