#pragma once

#include <map>
#include <string>
#include <vector>

#include "services/stack/stack_file.h"

namespace msact::stack {

/// Where things are on the host the units are for (absolute paths).
struct SystemdUnitSettings {
  std::string msact_stack;  ///< the msact-stack executable
  std::string stack_file;
  std::string role;           ///< empty: this host runs the whole stack
  std::string run_dir;        ///< so that `msact-stack status|logs|down` find the stack
  std::string working_dir;    ///< relative paths in the stack's commands start here
  std::string lcm_url;        ///< empty: the stack file's
  std::string user;           ///< empty: root
  std::string setup_network;  ///< deploy/setup-network; empty: no msact-network.service
  /// Baked in as Environment=: the variables the stack file used that were set when the units
  /// were made, so that the unit runs what `msact-stack up` would have run then.
  std::map<std::string, std::string> environment;
};

/// One unit file: its name (e.g. "msact-sim-eval.service") and content.
struct UnitFile {
  std::string name;
  std::string text;
};

/// The systemd units that run `stack` at boot: one service per stack and host role running
/// `msact-stack up` in the foreground (the supervisor restarts services, waits for their
/// heartbeats and logs per service, exactly as by hand), with KillMode=mixed so that systemd's
/// SIGTERM reaches only the supervisor, which stops the services in order (the arm bridge
/// parks), TimeoutStopSec covering every service's stop_timeout_s, Restart=on-failure; and,
/// when settings.setup_network is set, a oneshot msact-network.service (receive buffers and
/// the multicast route) that the stack unit requires. `local` are the services the role runs
/// (named in the description). Pure: the caller writes the files.
std::vector<UnitFile> MakeSystemdUnits(const StackSpec& stack,
                                       const std::vector<ServiceSpec>& local,
                                       const SystemdUnitSettings& settings);

/// "msact-<stack>.service", or "msact-<stack>-<role>.service" for one role.
std::string SystemdUnitName(const std::string& stack, const std::string& role);

}  // namespace msact::stack
