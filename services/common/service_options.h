#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "services/common/robot_spec.h"

namespace msact {

/// Flags every service shares. Parsed by CLI11 in main; library code receives the values.
struct CommonOptions {
  std::string lcm_url;  ///< empty: $LCM_DEFAULT_URL, else kDefaultLcmUrl
  std::string log_level = "info";
  std::string robot_config;  ///< JSON robot configuration; empty: the original ALOHA calibration
};

/// Adds --lcm-url, --log-level, --robot-config and --config (a TOML or INI file whose keys are
/// flag names, read by CLI11; flags on the command line win).
void AddCommonOptions(CLI::App* app, CommonOptions* options);

/// The robot configuration the options name. @throws ConfigError.
RobotConfig LoadRobotConfig(const CommonOptions& options);

/// Runs a service's main body and turns exceptions into one logged line and the exit status of
/// exit_codes.h, so every msact-* executable fails the same way: ConfigError (a flag or file
/// that cannot be used) exits kExitConfigError, anything else kExitFailure.
int RunMain(const std::string& service_name, const std::function<int()>& body);

}  // namespace msact
