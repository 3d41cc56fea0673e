#include "services/policy/model/benchmark.h"

#include <gtest/gtest.h>

namespace msact::policy {
namespace {

// The load doubles half-way through; each pair sees it alike, so the ratio stays 1.1, where a
// ratio of the two medians would not.
TEST(PairedRatioTest, IsTheMedianOfBackToBackRatiosWhateverTheLoadDoes) {
  const std::vector<double> act = {100, 100, 100, 200, 200, 200, 200};
  const std::vector<double> variant = {110, 110, 110, 220, 220, 220, 999};
  EXPECT_NEAR(PairedRatio(act, variant), 1.1, 1e-12);
}

TEST(PairedRatioTest, IgnoresUnpairedPassesAndIsZeroWithoutPairs) {
  EXPECT_NEAR(PairedRatio({10, 20}, {30, 40, 50}), 2.0, 1e-12);  // ratios 3 and 2: median 2
  EXPECT_EQ(PairedRatio({}, {1}), 0.0);
}

}  // namespace
}  // namespace msact::policy
