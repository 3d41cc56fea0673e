#include "services/common/logging.h"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include "services/common/robot_spec.h"

namespace msact {
namespace {

TEST(LoggingTest, TheLevelFlagSetsSpdlogsLevelAndAnUnknownOneIsAConfigError) {
  const spdlog::level::level_enum previous = spdlog::get_level();
  SetupLogging("msact-test", "warn");
  EXPECT_EQ(spdlog::get_level(), spdlog::level::warn);
  SetupLogging("msact-test", "off");
  EXPECT_EQ(spdlog::get_level(), spdlog::level::off);
  try {
    SetupLogging("msact-test", "verbose");
    FAIL() << "accepted an unknown level";
  } catch (const ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("'verbose'"), std::string::npos) << error.what();
  }
  EXPECT_EQ(spdlog::get_level(), spdlog::level::off);  // unchanged by the refused flag
  spdlog::set_level(previous);
}

TEST(LoggingTest, RateLimitedLogPassesOncePerIntervalAndCountsTheRest) {
  RateLimitedLog dut(1'000'000);
  int64_t suppressed = -1;
  EXPECT_TRUE(dut.ShouldLog(0, &suppressed));  // the first message always passes
  EXPECT_EQ(suppressed, 0);
  EXPECT_FALSE(dut.ShouldLog(10, &suppressed));
  EXPECT_FALSE(dut.ShouldLog(999'999, &suppressed));
  EXPECT_TRUE(dut.ShouldLog(1'000'000, &suppressed));
  EXPECT_EQ(suppressed, 2);
  EXPECT_TRUE(dut.ShouldLog(5'000'000, &suppressed));
  EXPECT_EQ(suppressed, 0);
}

}  // namespace
}  // namespace msact
