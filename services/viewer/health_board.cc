#include "services/viewer/health_board.h"

#include "services/common/channels.h"
#include "services/common/heartbeat_state.h"

namespace msact::viewer {

std::optional<int64_t> RejectedCommands(const service_heartbeat_t& heartbeat) {
  bool arm_side = false;
  int64_t total = 0;
  for (int i = 0; i < heartbeat.num_metrics; ++i) {
    const std::string& name = heartbeat.metric_names[i];
    if (name == "holding") arm_side = true;
    if (name.rfind("rejected_", 0) == 0) total += static_cast<int64_t>(heartbeat.metric_values[i]);
  }
  if (!arm_side) return std::nullopt;
  for (int i = 0; i < heartbeat.num_channels; ++i) {
    if (heartbeat.channel_names[i] == kCommandChannel) total += heartbeat.channel_invalid[i];
  }
  return total;
}

HealthBoard::HealthBoard(const Config& config) : config_(config) {}

int64_t HealthBoard::OnHeartbeat(const service_heartbeat_t& heartbeat, int64_t recv_utime) {
  auto [it, inserted] = rows_.try_emplace({heartbeat.service, heartbeat.host});
  Row& row = it->second;
  const std::optional<int64_t> rejected = RejectedCommands(heartbeat);
  int64_t newly_rejected = 0;
  if (!inserted) {
    const bool restarted =
        heartbeat.pid != row.last.pid || heartbeat.uptime_us < row.last.uptime_us;
    if (restarted) {
      ++row.restarts;
      row.received_hz = 0;
      row.rejected_total = -1;
    } else if (heartbeat.uptime_us > row.last.uptime_us) {
      row.received_hz = static_cast<double>(heartbeat.received - row.last.received) * 1e6 /
                        static_cast<double>(heartbeat.uptime_us - row.last.uptime_us);
    }
  }
  if (rejected) {
    if (row.rejected_total >= 0 && *rejected > row.rejected_total) {
      newly_rejected = *rejected - row.rejected_total;
    }
    row.rejected_total = *rejected;
  }
  row.last = heartbeat;
  row.recv_utime = recv_utime;
  return newly_rejected;
}

void HealthBoard::OnPolicyStatus(const policy_status_t& status, int64_t /*recv_utime*/) {
  policy_status_ = status;
}

std::vector<ServiceHealth> HealthBoard::Services(int64_t now_utime) const {
  std::vector<ServiceHealth> out;
  for (const auto& [key, row] : rows_) {
    const service_heartbeat_t& h = row.last;
    ServiceHealth s;
    s.service = h.service;
    s.host = h.host;
    s.pid = h.pid;
    s.state = HeartbeatStateName(h.state);
    s.detail = h.state_detail;
    s.uptime_s = static_cast<double>(h.uptime_us) / 1e6;
    s.silent_for_s = static_cast<double>(now_utime - row.recv_utime) / 1e6;
    s.silent = now_utime - row.recv_utime > config_.silent_after_us;
    s.received_hz = row.received_hz;
    s.received = h.received;
    s.dropped = h.dropped;
    s.invalid = h.invalid;
    s.errors = h.errors;
    s.restarts = row.restarts;
    for (int i = 0; i < h.num_metrics; ++i)
      s.metrics.emplace_back(h.metric_names[i], h.metric_values[i]);
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<Banner> HealthBoard::Banners(int64_t now_utime) const {
  return ServiceBanners(Services(now_utime));
}

std::vector<Banner> ServiceBanners(const std::vector<ServiceHealth>& services) {
  std::vector<Banner> out;
  for (const ServiceHealth& s : services) {
    const std::string who = s.service + " on " + s.host;
    if (s.silent) {
      out.push_back({"error", who + " is silent: no heartbeat for " +
                                  std::to_string(static_cast<int>(s.silent_for_s)) + " s"});
    } else if (s.state == "ERROR" || s.state == "DEGRADED") {
      out.push_back({s.state == "ERROR" ? "error" : "warning",
                     who + " is " + s.state + (s.detail.empty() ? "" : ": " + s.detail)});
    }
  }
  return out;
}

}  // namespace msact::viewer
