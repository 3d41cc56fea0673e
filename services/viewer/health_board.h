#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "msact/policy_status_t.hpp"
#include "msact/service_heartbeat_t.hpp"

namespace msact::viewer {

/// One row of the health table: the newest heartbeat of one service process.
struct ServiceHealth {
  std::string service;
  std::string host;
  int32_t pid = 0;
  std::string state;   ///< "STARTING", "RUNNING", "DEGRADED", "STOPPING", "ERROR"
  std::string detail;  ///< why it is not RUNNING
  double uptime_s = 0;
  double silent_for_s = 0;  ///< [s] since its last heartbeat arrived
  bool silent = false;      ///< no heartbeat within the silence limit
  double received_hz = 0;   ///< [Hz] messages received, between its last two heartbeats
  int64_t received = 0, dropped = 0, invalid = 0, errors = 0;
  int restarts = 0;  ///< times it came back with another pid or a smaller uptime
  std::vector<std::pair<std::string, double>> metrics;
};

/// A line the page shows above everything else.
struct Banner {
  std::string level;  ///< "error" or "warning"
  std::string text;
};

/// The health table: services from SERVICE_HEARTBEAT (one row per service and host, whatever
/// its pid), the policy's latency per stage from POLICY_STATUS, and the arm side's rejected
/// commands. Not thread-safe; ViewerService guards it.
class HealthBoard {
 public:
  struct Config {
    int64_t silent_after_us = 3'000'000;  ///< [us] heartbeats are 1 Hz: three missed
  };
  explicit HealthBoard(const Config& config);

  /// Returns how many commands the arm side newly reports rejected (0 for other services).
  int64_t OnHeartbeat(const service_heartbeat_t& heartbeat, int64_t recv_utime);
  void OnPolicyStatus(const policy_status_t& status, int64_t recv_utime);

  std::vector<ServiceHealth> Services(int64_t now_utime) const;
  const std::optional<policy_status_t>& policy_status() const { return policy_status_; }
  /// Silent services and services in ERROR or DEGRADED.
  std::vector<Banner> Banners(int64_t now_utime) const;

 private:
  struct Row {
    service_heartbeat_t last;
    int64_t recv_utime = 0;
    double received_hz = 0;
    int restarts = 0;
    int64_t rejected_total = -1;  // -1: not an arm-side service
  };
  Config config_;
  std::map<std::tuple<std::string, std::string>, Row> rows_;
  std::optional<policy_status_t> policy_status_;
};

/// The banners of these rows: silent services and services in ERROR or DEGRADED.
std::vector<Banner> ServiceBanners(const std::vector<ServiceHealth>& services);

/// The arm side's total of rejected commands in a heartbeat — the metrics `rejected_*` plus the
/// ALOHA_COMMAND messages its node found invalid — or nullopt for a service that is not the arm
/// side (the arm side reports a `holding` metric: msact-sim and msact-arm-bridge).
std::optional<int64_t> RejectedCommands(const service_heartbeat_t& heartbeat);

}  // namespace msact::viewer
