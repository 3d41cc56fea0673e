#include "services/arm_control/gate_flags.h"

#include <spdlog/spdlog.h>

#include "services/common/flag_vocabulary.h"
#include "services/common/service_options.h"

namespace msact::arm_control {

void AddGateFlags(CLI::App* app, CommandGateOptions* options, GateFlags* flags) {
  flags->sources = options->filter.allowed_sources;
  if (flags->sources.empty()) flags->sources = {"any"};
  app->add_option("--command-source", flags->sources,
                  "accept ALOHA_COMMAND only from these sources ('any': every source)")
      ->capture_default_str();
  app->add_option("--auth-key-file", flags->auth_key_file,
                  "shared key (hex): accept only ALOHA_COMMAND with a valid HMAC-SHA256. Needed "
                  "when LCM reaches other hosts")
      ->check(CLI::ExistingFile);
  AddDurationOption(app, "--command-max-age", &options->filter.max_age_us,
                    "commands older than this are stale (0s: no check; hosts need synced clocks)");
  AddDurationOption(app, "--watchdog", &options->watchdog_us,
                    "no valid command this long: hold (the arms have no brakes, so they hold, "
                    "never go limp)");
  app->add_option("--hold", flags->hold, "what a hold keeps: last_goal or current_position")
      ->capture_default_str();
  app->add_option("--max-step-rad", options->limits.max_step_rad,
                  "largest joint change per 20 ms tick [rad]; faster commands are slowed")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_option("--max-step-gripper", options->limits.max_step_gripper,
                  "largest gripper change per tick [normalised]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_option("--startup-tolerance-rad", options->startup.tolerance_rad,
                  "a first command farther than this from the present pose is approached at "
                  "the start-up ramp's speed [rad]")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app->add_option("--startup-ramp-rad", options->startup.ramp_step_rad,
                  "joint change per tick while ramping to a distant first command [rad]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
}

void ApplyGateFlags(const GateFlags& flags, CommandGateOptions* options) {
  options->filter.allowed_sources = flags.sources;
  if (flags.sources.size() == 1 && flags.sources[0] == "any") {
    options->filter.allowed_sources.clear();
  }
  if (!ParseHoldMode(flags.hold, &options->hold_mode)) {
    throw ConfigError("--hold: '" + flags.hold + "' (last_goal or current_position)");
  }
  if (!flags.auth_key_file.empty()) {
    std::string warning;
    options->filter.key = CommandKey::LoadFile(flags.auth_key_file, &warning);
    if (!warning.empty()) spdlog::warn("{}", warning);
    spdlog::info(
        "command authentication on: only ALOHA_COMMAND with a valid HMAC-SHA256 moves the arms");
  }
}

}  // namespace msact::arm_control
