#include "services/stack/backoff.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace msact::stack {
namespace {

TEST(StackRestartBackoffTest, DoublesUpToTheMaximumWhileRunsAreShort) {
  RestartBackoff dut({500, 4000, 30'000});
  EXPECT_EQ(dut.NextDelayMs(100), 500);
  EXPECT_EQ(dut.NextDelayMs(100), 1000);
  EXPECT_EQ(dut.NextDelayMs(100), 2000);
  EXPECT_EQ(dut.NextDelayMs(100), 4000);
  EXPECT_EQ(dut.NextDelayMs(29'999), 4000);
  EXPECT_EQ(dut.consecutive_restarts(), 5);
}

TEST(StackRestartBackoffTest, AHealthyRunStartsTheScheduleAgain) {
  RestartBackoff dut({500, 30'000, 10'000});
  dut.NextDelayMs(0);
  dut.NextDelayMs(0);
  EXPECT_EQ(dut.NextDelayMs(0), 2000);
  EXPECT_EQ(dut.NextDelayMs(10'000), 500);
  EXPECT_EQ(dut.consecutive_restarts(), 1);
  EXPECT_EQ(dut.NextDelayMs(0), 1000);
}

TEST(StackRestartBackoffTest, RejectsNonsense) {
  EXPECT_THROW(RestartBackoff({0, 1000, 0}), std::invalid_argument);
  EXPECT_THROW(RestartBackoff({2000, 1000, 0}), std::invalid_argument);
  EXPECT_THROW(RestartBackoff({500, 1000, -1}), std::invalid_argument);
}

}  // namespace
}  // namespace msact::stack
