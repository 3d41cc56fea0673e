#include "services/common/service_options.h"

#include <spdlog/spdlog.h>

#include "services/common/exit_codes.h"

namespace msact {

void AddCommonOptions(CLI::App* app, CommonOptions* options) {
  app->add_option("--lcm-url", options->lcm_url,
                  "LCM URL, e.g. udpm://239.255.76.67:7667?ttl=1 to reach a second host "
                  "(default: $LCM_DEFAULT_URL, else this host only)");
  app->add_option("--log-level", options->log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str();
  app->add_option("--robot-config", options->robot_config,
                  "robot configuration JSON (joint limits, gripper calibration); default: "
                  "original ALOHA")
      ->check(CLI::ExistingFile);
  app->set_config("--config", "", "read flags from a TOML or INI file");
}

RobotConfig LoadRobotConfig(const CommonOptions& options) {
  return options.robot_config.empty() ? RobotConfig::OriginalAloha()
                                      : RobotConfig::LoadFile(options.robot_config);
}

int RunMain(const std::string& service_name, const std::function<int()>& body) {
  try {
    return body();
  } catch (const ConfigError& error) {
    spdlog::critical("{} cannot start: {}", service_name, error.what());
    return kExitConfigError;
  } catch (const std::exception& error) {
    spdlog::critical("{} failed: {}", service_name, error.what());
    return kExitFailure;
  }
}

}  // namespace msact
