#include "services/common/service_options.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "services/common/exit_codes.h"

namespace msact {
namespace {

// One exit policy for every msact-* executable: scripts and the stack supervisor tell "could
// not start as asked" (2) from "failed while running" (1).
TEST(ServiceOptionsTest, RunMainMapsWhatWentWrongToTheExitPolicy) {
  EXPECT_EQ(RunMain("t", [] { return 0; }), kExitOk);
  EXPECT_EQ(RunMain("t", [] { return 7; }), 7) << "a body's own status passes through";
  EXPECT_EQ(RunMain("t", []() -> int { throw ConfigError("bad --flag"); }), kExitConfigError);
  EXPECT_EQ(RunMain("t", []() -> int { throw std::runtime_error("lost the bus"); }), kExitFailure);
}

TEST(ServiceOptionsTest, CommonFlagsAreSharedAndAMissingRobotConfigIsRefused) {
  CLI::App app;
  CommonOptions options;
  AddCommonOptions(&app, &options);
  app.parse("--lcm-url memq:// --log-level warn", false);
  EXPECT_EQ(options.lcm_url, "memq://");
  EXPECT_EQ(options.log_level, "warn");
  EXPECT_EQ(LoadRobotConfig(options).ToJson(), RobotConfig::OriginalAloha().ToJson());

  CLI::App again;
  CommonOptions other;
  AddCommonOptions(&again, &other);
  EXPECT_THROW(again.parse("--robot-config /nonexistent/robot.json", false), CLI::ValidationError);
}

}  // namespace
}  // namespace msact
