#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace msact::stack {

/// Thrown for a command that cannot be carried out as asked (unknown stack or service, a
/// command that names no executable, no services for the role).
class StackError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What msact-stack knows about the host it runs on; filled by main from the environment, so
/// that everything below reads no global state.
struct StackEnvironment {
  std::string root;        ///< repository root: ${MSACT_ROOT} in stack files
  std::string bin_dir;     ///< where this msact-stack is: bare msact-* commands are found here
  std::string stacks_dir;  ///< a STACK name means <stacks_dir>/<name>.toml
  std::vector<std::string> path_dirs;              ///< $PATH, searched after bin_dir
  std::map<std::string, std::string> environment;  ///< the caller's environment variables
  std::string host;                                ///< this host's name, as heartbeats carry it
  std::string cwd;                                 ///< services start in this directory
};

/// Which stack a command is about, and where it runs.
struct StackTarget {
  std::string stack;    ///< a name in stacks_dir, or the path of a .toml file
  std::string role;     ///< control-pc, gpu-host, any; empty: the whole stack on this host
  std::string run_dir;  ///< empty: DefaultRunDir
  std::string lcm_url;  ///< empty: the stack file's lcm_url, else $LCM_DEFAULT_URL, else default
};

struct UpOptions {
  StackTarget target;
  bool detach = false;             ///< daemonise the supervisor once start-up is reported
  bool dry_run = false;            ///< print what would start, start nothing
  double heartbeat_timeout_s = 0;  ///< > 0: overrides the stack's heartbeat_timeout_s
};
/// `msact-stack up`: starts and supervises this host's services until SIGINT/SIGTERM (or, with
/// detach, returns once start-up is reported and leaves a daemon supervising). Returns 0, or 1
/// when with detach some service did not report a heartbeat. @throws StackFileError,
/// StackError, RunDirError, LcmError.
int RunUp(const StackEnvironment& env, const UpOptions& options);

struct DownOptions {
  StackTarget target;
  double timeout_s = 0;  ///< > 0: how long to wait for the supervisor; default from the stack
};
/// `msact-stack down`: SIGTERM to the supervisor, which stops the services in order; then any
/// service process left without a supervisor is stopped the same way. Returns 0.
int RunDown(const StackEnvironment& env, const DownOptions& options);

struct StatusOptions {
  StackTarget target;
  bool once = false;           ///< print one table and exit (0: every service healthy, else 1)
  double wait_s = 2.5;         ///< --once: listen this long for heartbeats (less when all came)
  double stale_after_s = 3.5;  ///< a heartbeat older than this is STALE
};
/// `msact-stack status`: the stack's services with their heartbeat state, age and counters.
int RunStatus(const StackEnvironment& env, const StatusOptions& options);

struct LogsOptions {
  StackTarget target;
  std::string service;  ///< empty: the supervisor's and every service's log
  int lines = 50;       ///< last lines of each; < 0: all
  bool follow = false;  ///< then keep printing what is appended, until SIGINT
};
/// `msact-stack logs`.
int RunLogs(const StackEnvironment& env, const LogsOptions& options);

struct SystemdOptions {
  StackTarget target;
  std::string output_dir;  ///< empty: print the units
  std::string user;        ///< User= of the unit; empty: root
};
/// `msact-stack systemd`: unit files that run the stack at boot (see systemd_units.h).
int RunSystemd(const StackEnvironment& env, const SystemdOptions& options);

struct NetCheckOptions {
  std::string lcm_url;    ///< empty: $LCM_DEFAULT_URL, else kTwoHostLcmUrl
  bool listen = false;    ///< answer probes instead of sending them
  double timeout_s = 10;  ///< sender: wait this long for a first answer; listener: run this
                          ///< long (<= 0: until SIGINT)
  int probes = 20;        ///< per probe size
};
/// `msact-stack net-check`: does multicast reach the other host and back? Returns 0 when it
/// does (sender) or after listening; 1 when the check fails.
int RunNetCheck(const StackEnvironment& env, const NetCheckOptions& options);

/// `msact-stack list`: the stacks in stacks_dir with their descriptions and services.
int RunList(const StackEnvironment& env);

/// The URL for a stack split over two hosts: packets reach the local network but no router
/// beyond it (ttl=1), with receive buffers for raw frames (docs/design.md §6).
inline constexpr const char* kTwoHostLcmUrl =
    "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=16777216";

}  // namespace msact::stack
