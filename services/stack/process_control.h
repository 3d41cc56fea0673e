#pragma once

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "services/common/clock.h"
#include "services/stack/run_dir.h"
#include "services/stack/supervisor.h"

namespace msact::stack {

/// The path of the executable a stack command names: `name` itself when it contains a '/'
/// (relative to `working_dir`), else the first executable `name` in `search_dirs` (the build's
/// bin directory first, then $PATH, as the caller orders them); std::nullopt when none is.
std::optional<std::string> FindExecutable(const std::string& name,
                                          const std::vector<std::string>& search_dirs,
                                          const std::string& working_dir);

/// How PosixProcessControl starts services.
struct LaunchSettings {
  std::vector<std::string> search_dirs;            ///< for FindExecutable
  std::string working_dir;                         ///< every service's current directory
  std::map<std::string, std::string> environment;  ///< every service's base environment
};

/// ProcessControl on Linux: each service runs as the leader of its own process group (so a
/// signal reaches the helpers it starts, and a terminal's Ctrl-C reaches only the supervisor,
/// which then stops the stack in order), with stdin from /dev/null, stdout and stderr appended
/// to the run directory's logs/<service>.log (a header line per start), no file descriptor of the
/// supervisor beyond those, the settings' environment overlaid by the service's `env`, and
/// its ProcessRecord in pids/<service>.pid while it runs (so `down` finds it even when the
/// supervisor is gone). Reaps any child of this process.
/// `run_dir` and `clock` are borrowed and must outlive it. Not thread-safe.
class PosixProcessControl final : public ProcessControl {
 public:
  PosixProcessControl(LaunchSettings settings, const RunDir* run_dir, Clock* clock);

  /// @throws std::runtime_error when the executable is missing or cannot be spawned.
  int Start(const ServiceSpec& service) override;
  void SignalGroup(int pgid, int signal) override;
  bool GroupAlive(int pgid) override;
  std::vector<std::pair<int, ExitStatus>> ReapExited() override;

 private:
  LaunchSettings settings_;
  const RunDir* run_dir_;
  Clock* clock_;
  std::map<int, std::string> names_;  ///< pid -> service, for its pid file
};

}  // namespace msact::stack
