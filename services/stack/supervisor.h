#pragma once

#include <cstdint>
#include <functional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "msact/service_heartbeat_t.hpp"
#include "services/common/clock.h"
#include "services/stack/backoff.h"
#include "services/stack/stack_file.h"

namespace msact::stack {

/// How a child process ended.
struct ExitStatus {
  int exit_code = 0;  ///< when it exited normally
  int signal = 0;     ///< non-zero: killed by this signal
  bool failed() const { return signal != 0 || exit_code != 0; }
  /// "exit code 1", "killed by signal 9 (Killed)".
  std::string Describe() const;
};

/// What the supervisor needs from the operating system, behind an interface so that its
/// schedule (start order, heartbeat waits, restarts, the stop sequence) is tested without
/// processes. PosixProcessControl (process_control.h) is the real one.
class ProcessControl {
 public:
  virtual ~ProcessControl() = default;
  /// Starts `service` as the leader of a new process group; returns its pid (= the group id).
  /// @throws std::runtime_error when it cannot be started.
  virtual int Start(const ServiceSpec& service) = 0;
  /// Sends `signal` to every process of group `pgid`; nothing when the group is gone.
  virtual void SignalGroup(int pgid, int signal) = 0;
  /// True while some process of group `pgid` exists (the leader may have exited already).
  virtual bool GroupAlive(int pgid) = 0;
  /// Children that exited since the last call, reaped: (pid, how it ended).
  virtual std::vector<std::pair<int, ExitStatus>> ReapExited() = 0;
};

/// Settings of one supervisor, from the stack file and the command line.
struct SupervisorConfig {
  std::string host;                       ///< this host's name: local heartbeats carry it
  int64_t heartbeat_timeout_ms = 30'000;  ///< report a service silent this long after its start
  int64_t heartbeat_silence_ms = 5'000;   ///< report a running service that stops beating
  int64_t kill_wait_ms = 5'000;           ///< after SIGKILL, give up waiting for a group
  BackoffConfig backoff;
  std::string log_dir;  ///< named in messages: where <service>.log is
};

/// Snapshot of one supervised service, for the supervisor's heartbeat metrics.
struct SupervisedStatus {
  std::string name;
  int restarts = 0;       ///< starts after the first
  std::string phase;      ///< waiting, running, restart-pending, stopping, exited
  bool finished = false;  ///< exited with code 0 and not restarted: a job that is done
};

/// The `msact-stack up` supervisor for this host's services of one stack: starts them in the
/// stack's order (a service with `after` once those have published a heartbeat), reports each
/// service's first SERVICE_HEARTBEAT or its absence after heartbeat_timeout_ms, restarts a
/// service that exits (per its restart policy, with RestartBackoff) and reports why, reports a
/// running service whose heartbeat stops, and on RequestStop() stops them in reverse order:
/// SIGTERM to the process group, SIGKILL after the service's stop_timeout_ms, one service at a
/// time so that commanders stop before the arm side parks.
///
/// A local heartbeat counts only when service name, host and pid match the running child, so a
/// heartbeat of the process before a restart (or of another host) is never taken for the new
/// one; an `after` naming a service of another role waits for its heartbeat from any host.
///
/// Every report is one line to `report` (the caller prints and logs it). Time comes from the
/// borrowed clock; `process` is borrowed too; both must outlive the supervisor. Not
/// thread-safe: call everything from one thread (the one that handles LCM).
class Supervisor {
 public:
  using Report = std::function<void(const std::string& line)>;

  /// `local` are the services this host runs (ServicesForRole), `stack` the whole stack (for
  /// `after` dependencies on other hosts).
  Supervisor(const SupervisorConfig& config, const StackSpec& stack, std::vector<ServiceSpec> local,
             ProcessControl* process, Clock* clock, Report report);
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// Feed every SERVICE_HEARTBEAT received.
  void OnHeartbeat(const service_heartbeat_t& heartbeat);
  /// Reaps exits, starts and restarts what is due, reports timeouts, advances a stop. Call it
  /// every ~100 ms.
  void Poll();

  /// True once every service has published its first heartbeat or been reported silent.
  bool startup_done() const { return startup_done_; }
  /// Services that had not published a heartbeat when startup ended.
  const std::vector<std::string>& startup_missing() const { return startup_missing_; }

  /// Starts the stop sequence (idempotent); Poll() carries it out.
  void RequestStop();
  bool stopping() const { return stopping_; }
  /// True when a requested stop has finished: no process of the stack is left.
  bool stopped() const;

  std::vector<SupervisedStatus> statuses() const;
  /// Empty when every service runs and beats; else what is wrong, e.g. "policy: no heartbeat".
  std::string Problems() const;

 private:
  enum class Phase { kWaiting, kRunning, kRestartPending, kStopping, kExited };
  struct Service {
    Service(ServiceSpec s, const BackoffConfig& b) : spec(std::move(s)), backoff(b) {}
    ServiceSpec spec;
    RestartBackoff backoff;
    Phase phase = Phase::kWaiting;
    int pid = -1;
    int64_t started_ns = 0;  ///< of the current run
    int64_t restart_at_ns = 0;
    int restarts = 0;
    bool heartbeat = false;  ///< seen in the current run
    bool ever_heartbeat = false;
    bool settled = false;  ///< first heartbeat or its timeout reported
    bool silent = false;   ///< silence reported, not yet back
    int64_t last_heartbeat_ns = 0;
    int8_t last_state = -1;
    bool leader_exited = false;  ///< while stopping
    ExitStatus exit;             ///< of the last run
    int64_t stop_deadline_ns = 0;
    bool killed = false;
    bool signalled = false;
  };

  void Start(Service* service, int64_t now_ns);
  void OnExit(Service* service, const ExitStatus& status, int64_t now_ns);
  bool DependenciesReady(const Service& service, int64_t now_ns);
  void CheckHeartbeatDeadlines(Service* service, int64_t now_ns);
  void CheckStartupDone();
  void AdvanceStop(int64_t now_ns);
  Service* FindByPid(int pid);
  double SecondsSince(int64_t since_ns, int64_t now_ns) const;

  SupervisorConfig config_;
  StackSpec stack_;
  std::vector<Service> services_;
  ProcessControl* process_;
  Clock* clock_;
  Report report_;
  std::set<std::string> heard_;  ///< heartbeat names heard from any host
  int64_t created_ns_;
  bool startup_done_ = false;
  std::vector<std::string> startup_missing_;
  bool stopping_ = false;
  size_t stop_index_ = 0;  ///< into services_, counted from the back
};

}  // namespace msact::stack
