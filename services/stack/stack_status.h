#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "msact/service_heartbeat_t.hpp"
#include "services/common/heartbeat_state.h"
#include "services/stack/stack_file.h"

namespace msact::stack {

/// The SERVICE_HEARTBEAT `service` name of the supervisor of `stack` (one per host that runs it).
std::string SupervisorHeartbeatName(const std::string& stack);
/// Metric names the supervisor publishes per service in its heartbeat.
std::string RestartsMetric(const std::string& service);
/// The supervisor heartbeat's metric that is 1 once `service` finished: exit code 0, no restart
/// (a job such as sim-record's scripted teleoperator).
std::string FinishedMetric(const std::string& service);

/// The newest heartbeat of every (service, host) heard, with when it arrived. Not thread-safe.
class HeartbeatTable {
 public:
  struct Entry {
    service_heartbeat_t heartbeat;
    int64_t received_ns = 0;  ///< [ns] monotonic time it arrived
  };

  void Observe(const service_heartbeat_t& heartbeat, int64_t now_ns);
  /// The newest heartbeat named `service`; from `host` and `pid` when they are given (non-empty,
  /// > 0); nullptr when none was heard.
  const Entry* Find(const std::string& service, const std::string& host = "", int pid = -1) const;
  /// Every supervisor heartbeat of `stack` (one per host).
  std::vector<const Entry*> Supervisors(const std::string& stack) const;

 private:
  std::map<std::pair<std::string, std::string>, Entry> entries_;
};

/// One line of `msact-stack status`.
struct StatusRow {
  std::string service;
  std::string role;
  std::string host;   ///< of the heartbeat; empty when none was heard
  int pid = -1;       ///< local process, else the heartbeat's pid, else -1
  std::string state;  ///< heartbeat state, "-" when none was heard
  double age_s = -1;  ///< since the last heartbeat; < 0 when none
  int64_t received = 0, dropped = 0, invalid = 0, errors = 0;
  int restarts = -1;  ///< from a supervisor heartbeat; -1 when unknown
  std::string detail;
  /// A heartbeat no older than the limit, RUNNING or DEGRADED; or a job that finished (state
  /// "FINISHED", whatever its last heartbeat).
  bool healthy = false;
};

/// The rows for `services` at `now_ns`. A heartbeat older than `stale_after_s` makes the row
/// unhealthy ("STALE"). `local_pids` holds this host's live service processes by service name
/// (from the run directory).
std::vector<StatusRow> BuildStatusRows(const std::vector<ServiceSpec>& services,
                                       const std::string& stack_name,
                                       const HeartbeatTable& heartbeats,
                                       const std::map<std::string, int>& local_pids,
                                       const std::string& this_host, int64_t now_ns,
                                       double stale_after_s);
/// An aligned text table with a header line.
std::string FormatStatusTable(const std::vector<StatusRow>& rows);

}  // namespace msact::stack
