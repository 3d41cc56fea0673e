#include "services/common/statistics.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace msact {
namespace {

TEST(StatisticsTest, WilsonIntervalReproducesThePapersFigures) {
  // The paper's Table "Inference latency and overall success rate", 400 trials each.
  Interval dp = WilsonInterval(0, 400);
  EXPECT_NEAR(100 * dp.lo, 0.00, 0.005);
  EXPECT_NEAR(100 * dp.hi, 1.63, 0.005);
  Interval act = WilsonInterval(93, 400);  // 23.25%
  EXPECT_NEAR(100 * act.lo, 18.27, 0.005);
  EXPECT_NEAR(100 * act.hi, 29.10, 0.005);
  Interval smolvla = WilsonInterval(61, 400);  // 15.25%
  EXPECT_NEAR(100 * smolvla.lo, 11.19, 0.005);
  EXPECT_NEAR(100 * smolvla.hi, 20.44, 0.005);
  EXPECT_DOUBLE_EQ(WilsonInterval(5, 5).hi, 1.0);
  EXPECT_DOUBLE_EQ(WilsonInterval(0, 0).lo, 0.0);
}

TEST(StatisticsTest, FisherExactTestReproducesPublishedPValues) {
  // Fisher's lady tasting tea (3 of 4 cups right each way): p = 0.4857.
  EXPECT_NEAR(FisherExactTwoSided(3, 4, 1, 4), 0.4857, 5e-5);
  // Wikipedia's dieting example (1 of 12 men, 9 of 12 women): p = 0.002759.
  EXPECT_NEAR(FisherExactTwoSided(1, 12, 9, 12), 0.002759, 5e-7);
  // The test is symmetric in its rows and in success / failure.
  EXPECT_NEAR(FisherExactTwoSided(9, 12, 1, 12), 0.002759, 5e-7);
  EXPECT_NEAR(FisherExactTwoSided(11, 12, 3, 12), 0.002759, 5e-7);
  // Equal proportions are no evidence at all; an empty margin gives no test.
  EXPECT_DOUBLE_EQ(FisherExactTwoSided(5, 10, 5, 10), 1.0);
  EXPECT_DOUBLE_EQ(FisherExactTwoSided(0, 10, 0, 10), 1.0);
  EXPECT_DOUBLE_EQ(FisherExactTwoSided(3, 3, 0, 0), 1.0);
  EXPECT_THROW(FisherExactTwoSided(4, 3, 0, 2), std::invalid_argument);
}

}  // namespace
}  // namespace msact
