#include "services/common/statistics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace msact {

Interval WilsonInterval(int64_t successes, int64_t trials, double z) {
  if (trials <= 0) return {0, 1};
  const double n = static_cast<double>(trials);
  const double p = successes / n;
  const double z2 = z * z;
  const double denominator = 1 + z2 / n;
  const double centre = (p + z2 / (2 * n)) / denominator;
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denominator;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

namespace {

double LogChoose(int64_t n, int64_t k) {
  return std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0);
}

}  // namespace

double FisherExactTwoSided(int64_t successes_a, int64_t trials_a, int64_t successes_b,
                           int64_t trials_b) {
  if (successes_a < 0 || successes_b < 0 || successes_a > trials_a || successes_b > trials_b) {
    throw std::invalid_argument("Fisher exact test: successes must lie in 0..trials");
  }
  const int64_t successes = successes_a + successes_b;
  const int64_t total = trials_a + trials_b;
  if (trials_a == 0 || trials_b == 0 || successes == 0 || successes == total) return 1.0;
  // Row a's success count x ranges over [lo, hi] with the margins fixed.
  const int64_t lo = std::max<int64_t>(0, successes - trials_b);
  const int64_t hi = std::min(successes, trials_a);
  std::vector<double> log_p;
  for (int64_t x = lo; x <= hi; ++x) {
    log_p.push_back(LogChoose(trials_a, x) + LogChoose(trials_b, successes - x) -
                    LogChoose(total, successes));
  }
  const double observed = log_p[static_cast<size_t>(successes_a - lo)];
  double p = 0;
  for (double lp : log_p) {
    if (lp <= observed + std::log1p(1e-7)) p += std::exp(lp);
  }
  return std::min(1.0, p);
}

}  // namespace msact
