#include "services/stack/stack_status.h"

#include <algorithm>
#include <cstdio>

namespace msact::stack {

std::string SupervisorHeartbeatName(const std::string& stack) { return "msact-stack:" + stack; }
std::string RestartsMetric(const std::string& service) { return service + ".restarts"; }
std::string FinishedMetric(const std::string& service) { return service + ".finished"; }

void HeartbeatTable::Observe(const service_heartbeat_t& heartbeat, int64_t now_ns) {
  entries_[{heartbeat.service, heartbeat.host}] = Entry{heartbeat, now_ns};
}

const HeartbeatTable::Entry* HeartbeatTable::Find(const std::string& service,
                                                  const std::string& host, int pid) const {
  const Entry* newest = nullptr;
  for (const auto& [key, entry] : entries_) {
    if (key.first != service || (!host.empty() && key.second != host) ||
        (pid > 0 && entry.heartbeat.pid != pid)) {
      continue;
    }
    if (newest == nullptr || entry.received_ns > newest->received_ns) newest = &entry;
  }
  return newest;
}

std::vector<const HeartbeatTable::Entry*> HeartbeatTable::Supervisors(
    const std::string& stack) const {
  std::vector<const Entry*> out;
  for (const auto& [key, entry] : entries_) {
    if (key.first == SupervisorHeartbeatName(stack)) out.push_back(&entry);
  }
  return out;
}

std::vector<StatusRow> BuildStatusRows(const std::vector<ServiceSpec>& services,
                                       const std::string& stack_name,
                                       const HeartbeatTable& heartbeats,
                                       const std::map<std::string, int>& local_pids,
                                       const std::string& this_host, int64_t now_ns,
                                       double stale_after_s) {
  std::vector<StatusRow> rows;
  for (const ServiceSpec& service : services) {
    StatusRow row;
    row.service = service.name;
    row.role = HostRoleName(service.role);
    const auto process = local_pids.find(service.name);
    const int local_pid = process == local_pids.end() ? -1 : process->second;
    // This host's running process speaks for the service; else whoever beats under its name.
    const HeartbeatTable::Entry* entry =
        local_pid > 0 ? heartbeats.Find(service.heartbeat, this_host, local_pid) : nullptr;
    if (entry == nullptr) entry = heartbeats.Find(service.heartbeat);
    row.pid = local_pid;
    row.state = "-";
    if (entry != nullptr) {
      const service_heartbeat_t& hb = entry->heartbeat;
      row.host = hb.host;
      if (row.pid < 0) row.pid = hb.pid;
      row.age_s = static_cast<double>(now_ns - entry->received_ns) / 1e9;
      row.state = HeartbeatStateName(hb.state);
      row.received = hb.received;
      row.dropped = hb.dropped;
      row.invalid = hb.invalid;
      row.errors = hb.errors;
      row.detail = hb.state_detail;
      const bool live = hb.state == service_heartbeat_t::STATE_RUNNING ||
                        hb.state == service_heartbeat_t::STATE_DEGRADED;
      row.healthy = live && row.age_s <= stale_after_s;
      if (row.age_s > stale_after_s) row.state = "STALE";
    } else if (service.heartbeat.empty()) {
      row.state = local_pid > 0 ? "(no heartbeat)" : "-";
      row.healthy = local_pid > 0;
    }
    for (const HeartbeatTable::Entry* supervisor : heartbeats.Supervisors(stack_name)) {
      const service_heartbeat_t& hb = supervisor->heartbeat;
      for (int m = 0; m < hb.num_metrics; ++m) {
        if (hb.metric_names[m] == RestartsMetric(service.name)) {
          row.restarts = static_cast<int>(hb.metric_values[m]);
        } else if (hb.metric_names[m] == FinishedMetric(service.name) && hb.metric_values[m] > 0) {
          row.state = "FINISHED";
          row.healthy = true;
        }
      }
    }
    rows.push_back(row);
  }
  return rows;
}

std::string FormatStatusTable(const std::vector<StatusRow>& rows) {
  std::vector<std::vector<std::string>> cells = {{"SERVICE", "ROLE", "HOST", "PID", "STATE", "AGE",
                                                  "RECEIVED", "DROPPED", "INVALID", "ERRORS",
                                                  "RESTARTS", "DETAIL"}};
  for (const StatusRow& r : rows) {
    char age[32] = "-";
    if (r.age_s >= 0) std::snprintf(age, sizeof(age), "%.1fs", r.age_s);
    const bool heard = r.age_s >= 0;
    auto count = [heard](int64_t v) { return heard ? std::to_string(v) : std::string("-"); };
    cells.push_back({r.service, r.role, r.host.empty() ? "-" : r.host,
                     r.pid > 0 ? std::to_string(r.pid) : "-", r.state, age, count(r.received),
                     count(r.dropped), count(r.invalid), count(r.errors),
                     r.restarts >= 0 ? std::to_string(r.restarts) : "-", r.detail});
  }
  std::vector<size_t> widths(cells[0].size(), 0);
  for (const auto& line : cells) {
    for (size_t c = 0; c < line.size(); ++c) widths[c] = std::max(widths[c], line[c].size());
  }
  std::string out;
  for (const auto& line : cells) {
    std::string text;
    for (size_t c = 0; c < line.size(); ++c) {
      text += line[c];
      if (c + 1 < line.size()) text += std::string(widths[c] - line[c].size() + 2, ' ');
    }
    while (!text.empty() && text.back() == ' ') text.pop_back();
    out += text + "\n";
  }
  return out;
}

}  // namespace msact::stack
