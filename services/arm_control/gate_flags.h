#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "services/arm_control/command_gate.h"

namespace msact::arm_control {

/// The command gate's flags as text, before ApplyGateFlags() checks them.
struct GateFlags {
  /// --command-source: the commanders accepted; "any" accepts every source.
  std::vector<std::string> sources;
  std::string auth_key_file;  ///< --auth-key-file: empty, no authentication
  std::string hold = "last_goal";
};

/// Adds the gate's flags, the same in every arm side (msact-arm-bridge run, msact-sim run/eval):
/// --command-source, --auth-key-file, --command-max-age, --watchdog, --hold,
/// --max-step-rad, --max-step-gripper, --startup-tolerance-rad, --startup-ramp-rad.
/// Numbers go straight into `options`; `flags` starts from `options`' sources.
void AddGateFlags(CLI::App* app, CommandGateOptions* options, GateFlags* flags);

/// Completes `options` from `flags`: the sources, the hold mode, the key (with a warning
/// logged when its file is readable by others). @throws ConfigError naming the flag.
void ApplyGateFlags(const GateFlags& flags, CommandGateOptions* options);

}  // namespace msact::arm_control
