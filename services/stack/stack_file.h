#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "services/stack/backoff.h"
#include "services/stack/variables.h"

namespace msact::stack {

/// Thrown for a stack file that cannot be used; the message names the file, the line and the
/// field, e.g. "sim-eval.toml:14: service 'sim': role: unknown role 'gpu' (control-pc, gpu-host,
/// any)".
class StackFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The host a service runs on in a stack split over two hosts (docs/design.md §1).
enum class HostRole {
  kControlPc,  ///< cameras, arm bridge, recorder: the host wired to the rig (or the sim)
  kGpuHost,    ///< the policy
  kAny,        ///< every host that brings the stack up
};
/// "control-pc", "gpu-host", "any" <-> HostRole. ParseHostRole @throws std::invalid_argument.
HostRole ParseHostRole(const std::string& name);
const char* HostRoleName(HostRole role);

/// When a service that exited is started again (the names are systemd's).
enum class RestartPolicy {
  kAlways,     ///< whatever its exit status (the default: long-running services)
  kOnFailure,  ///< only after a non-zero exit or a signal (one-shot jobs such as scripted teleop)
  kNever,
};
const char* RestartPolicyName(RestartPolicy policy);

/// One service of a stack, with every ${...} already expanded.
struct ServiceSpec {
  std::string name;               ///< unique in the stack, [A-Za-z0-9_-]; names its log file
  std::vector<std::string> argv;  ///< argv[0] as written (a bare name is looked up at start)
  HostRole role = HostRole::kAny;
  std::string heartbeat;  ///< SERVICE_HEARTBEAT `service` it publishes; empty: none
  RestartPolicy restart = RestartPolicy::kAlways;
  std::vector<std::string> after;    ///< services (listed earlier) whose heartbeat starts this one
  int64_t stop_timeout_ms = 10'000;  ///< SIGTERM, then SIGKILL after this long
  std::map<std::string, std::string> env;  ///< the stack's [env] overlaid by the service's
  int line = 0;                            ///< of its [[service]] header, for messages
  /// Non-empty: the service cannot run, because a variable it needs is unset (the message says
  /// which and where). Kept instead of thrown, so that a host of another role, which does not
  /// run the service, needs no value for it (CheckRunnable throws it where it runs).
  std::string unresolved;
};

/// A parsed stack file: what runs, where, and how it is supervised.
struct StackSpec {
  std::string name;    ///< the file's stem, e.g. "sim-eval"
  std::string source;  ///< the path it was read from (messages)
  std::string description;
  std::string lcm_url;                    ///< [stack] lcm_url expanded; empty: the file sets none
  int64_t heartbeat_timeout_ms = 30'000;  ///< `up` reports a service silent this long after start
  BackoffConfig restart_backoff;
  std::map<std::string, std::string> env;  ///< [env], expanded
  std::vector<ServiceSpec> services;       ///< in start order (the file's order)
};

/// Parses a stack file:
///
///   [stack]                       # optional
///   description = "..."
///   lcm_url = "${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0}"
///   heartbeat_timeout_s = 30
///   restart_delay_s = 0.5         # restart backoff: first delay,
///   restart_max_delay_s = 30      #   doubling up to this,
///   restart_reset_after_s = 30    #   back to the first after a run this long
///   [env]                         # optional: environment of every service
///   OPENBLAS_NUM_THREADS = "1"
///   [[service]]                   # one per service, started in this order
///   name = "sim"
///   command = "msact-sim run --mode realtime"   # or an array of words
///   role = "control-pc"           # control-pc | gpu-host | any (default)
///   heartbeat = "msact-sim"       # default: the command's file name; "" for none
///   restart = "always"            # always (default) | on-failure | never
///   after = ["recorder"]          # start once these have published a heartbeat
///   stop_timeout_s = 10           # SIGTERM -> SIGKILL grace
///   env = { KEY = "value" }
///
/// Every string is expanded with ExpandVariables; a variable is looked up in the service's
/// `env`, then [env], then `variables`. Unknown keys, wrong types, duplicate names, unknown
/// roles, `after` names that are not listed earlier and malformed ${...} are errors; an unset
/// variable is an error in [stack] and [env], and marks a service `unresolved`.
/// @throws StackFileError naming `source_name`, the line and the field.
StackSpec ParseStackFile(const std::string& text, const std::string& source_name,
                         const VariableLookup& variables);

/// Reads and parses the file at `path`; the stack's name is the file's stem.
/// @throws StackFileError (also when the file cannot be read).
StackSpec LoadStackFile(const std::string& path, const VariableLookup& variables);

/// @throws StackFileError with the first `unresolved` message of `services`.
void CheckRunnable(const std::vector<ServiceSpec>& services);

/// The services a host of `role` runs: all of them when `role` is empty (one host runs the
/// whole stack), else those of that role and those of role `any`; in start order.
std::vector<ServiceSpec> ServicesForRole(const StackSpec& stack, std::optional<HostRole> role);

}  // namespace msact::stack
