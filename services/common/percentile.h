#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace msact {

/// The p-th percentile (p in 0..100) of `values` by nearest rank: the smallest value with at
/// least p% of the values at or below it (p = 0 gives the minimum); 0 for an empty vector. The
/// one convention every latency and benchmark figure uses. Header-only, so the model library
/// (built without the services on a GPU host) shares it. Takes a copy: nth_element reorders.
template <typename T>
double Percentile(std::vector<T> values, double p) {
  if (values.empty()) return 0.0;
  const double last = static_cast<double>(values.size() - 1);
  const size_t rank = static_cast<size_t>(
      std::clamp(std::ceil(p / 100.0 * static_cast<double>(values.size())) - 1.0, 0.0, last));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(rank),
                   values.end());
  return static_cast<double>(values[rank]);
}

}  // namespace msact
