#pragma once

#include <cstdint>

namespace msact {

/// A binomial proportion's confidence interval [lo, hi] in 0..1.
struct Interval {
  double lo = 0;
  double hi = 0;
};

/// The Wilson score interval for `successes` out of `trials` at normal quantile `z`
/// (2.5758 for 99%, the paper's statistic). trials = 0 gives [0, 1].
Interval WilsonInterval(int64_t successes, int64_t trials, double z = 2.5758293035489);

/// The two-sided p-value of Fisher's exact test on the 2x2 table
///   successes_a | trials_a - successes_a
///   successes_b | trials_b - successes_b
/// : the probability, under the hypergeometric law with the table's margins, of every table at
/// most as likely as the observed one (R's fisher.test convention, with its 1e-7 relative
/// tolerance for ties). 1 when either row or column is empty.
/// @throws std::invalid_argument when a count is negative or exceeds its trials.
double FisherExactTwoSided(int64_t successes_a, int64_t trials_a, int64_t successes_b,
                           int64_t trials_b);

}  // namespace msact
