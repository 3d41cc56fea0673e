#include "services/arm_control/gate_flags.h"

#include <gtest/gtest.h>

#include "services/common/service_options.h"

namespace msact::arm_control {
namespace {

// The flags as an operator types them on either arm side, and what the gate gets.
TEST(GateFlagsTest, TheFlagsFillTheGateInItsUnits) {
  CLI::App app;
  CommandGateOptions options;
  GateFlags flags;
  AddGateFlags(&app, &options, &flags);
  app.parse(
      "--command-source policy --watchdog 80ms --command-max-age 0.5s --hold current_position "
      "--max-step-rad 0.05",
      false);
  ApplyGateFlags(flags, &options);
  EXPECT_EQ(options.watchdog_us, 80'000);
  EXPECT_EQ(options.filter.max_age_us, 500'000);
  EXPECT_EQ(options.filter.allowed_sources, std::vector<std::string>{"policy"});
  EXPECT_EQ(options.hold_mode, HoldMode::kCurrentPosition);
  EXPECT_DOUBLE_EQ(options.limits.max_step_rad, 0.05);
  EXPECT_FALSE(options.filter.key.has_value());
}

TEST(GateFlagsTest, AnyAcceptsEverySourceAndAnUnknownHoldIsAConfigError) {
  CLI::App app;
  CommandGateOptions options;
  options.filter.allowed_sources = {"policy"};
  GateFlags flags;
  AddGateFlags(&app, &options, &flags);
  app.parse("--command-source any --hold limp", false);
  EXPECT_THROW(ApplyGateFlags(flags, &options), ConfigError);
  flags.hold = "last_goal";
  ApplyGateFlags(flags, &options);
  EXPECT_TRUE(options.filter.allowed_sources.empty());

  CLI::App bare;
  CommandGateOptions untouched;
  GateFlags more;
  AddGateFlags(&bare, &untouched, &more);
  EXPECT_THROW(bare.parse("--watchdog 60", false), CLI::ValidationError) << "a unit is required";
}

}  // namespace
}  // namespace msact::arm_control
