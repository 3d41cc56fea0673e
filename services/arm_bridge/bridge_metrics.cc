// ArmBridge's accounting: the windows of the timing figures, BridgeStats, the heartbeat's
// metrics and the service state they imply.
#include "services/arm_bridge/bridge.h"
#include "services/common/percentile.h"

namespace msact::arm_bridge {

void ArmBridge::Window::Add(double value) {
  if (values_.size() < kCapacity) {
    values_.push_back(static_cast<float>(value));
  } else {
    values_[next_] = static_cast<float>(value);
    next_ = (next_ + 1) % kCapacity;
  }
}

double ArmBridge::Window::Percentile(double p) const { return msact::Percentile(values_, p); }

BridgeStats ArmBridge::stats() const {
  BridgeStats s = stats_;
  s.period_error_p50_us = period_errors_us_.Percentile(50);
  s.period_error_p99_us = period_errors_us_.Percentile(99);
  s.bus_cycle_p50_us = bus_cycles_us_.Percentile(50);
  s.bus_cycle_p99_us = bus_cycles_us_.Percentile(99);
  s.command_latency_p50_us = latencies_us_.Percentile(50);
  s.command_latency_p99_us = latencies_us_.Percentile(99);
  s.command_age_p50_us = ages_us_.Percentile(50);
  s.command_age_p99_us = ages_us_.Percentile(99);
  return s;
}

void ArmBridge::UpdateMetrics() {
  const BridgeStats s = stats();
  node_->SetMetric("ticks", static_cast<double>(s.ticks));
  node_->SetMetric("goal_writes", static_cast<double>(s.goal_writes));
  for (const auto& [name, value] : gate_.Metrics(node_->counters(kCommandChannel).invalid)) {
    node_->SetMetric(name, value);
  }
  node_->SetMetric("rejected_not_ready", static_cast<double>(s.commands_ignored_not_ready));
  node_->SetMetric("chunks_accepted", static_cast<double>(s.chunks_accepted));
  node_->SetMetric("chunks_rejected", static_cast<double>(s.chunks_rejected));
  dxl::BusCounters bus;
  int faulted = 0;
  std::string faults;
  for (const ArmInterface* arm : ActiveArms()) {
    const dxl::BusCounters& c = arm->bus_counters();
    bus.timeouts += c.timeouts;
    bus.crc_errors += c.crc_errors;
    bus.corrupt += c.corrupt;
    bus.retries += c.retries;
    bus.port_errors += c.port_errors;
    if (arm->faulted()) {
      ++faulted;
      if (!faults.empty()) faults += "; ";
      faults += arm->fault();
    }
  }
  node_->SetMetric("arms_faulted", faulted);
  node_->SetMetric("arm_recoveries", static_cast<double>(s.recoveries));
  node_->SetMetric("bus_timeouts", static_cast<double>(bus.timeouts));
  node_->SetMetric("bus_crc_errors", static_cast<double>(bus.crc_errors));
  node_->SetMetric("bus_corrupt", static_cast<double>(bus.corrupt));
  node_->SetMetric("bus_retries", static_cast<double>(bus.retries));
  node_->SetMetric("bus_port_errors", static_cast<double>(bus.port_errors));
  node_->SetMetric("period_error_p50_us", s.period_error_p50_us);
  node_->SetMetric("period_error_p99_us", s.period_error_p99_us);
  node_->SetMetric("bus_cycle_p50_us", s.bus_cycle_p50_us);
  node_->SetMetric("bus_cycle_p99_us", s.bus_cycle_p99_us);
  node_->SetMetric("command_latency_p50_us", s.command_latency_p50_us);
  node_->SetMetric("command_latency_p99_us", s.command_latency_p99_us);
  faults_ = faults;
  ReportServiceState();
}

void ArmBridge::ReportServiceState() {
  if (!ready_) return;
  if (!faults_.empty()) {
    node_->SetState(service_heartbeat_t::STATE_DEGRADED, faults_);
  } else if (gate_.holding() && gate_.watchdog().ever_fed() &&
             options_.mode == BridgeMode::kFollower) {
    node_->SetState(service_heartbeat_t::STATE_DEGRADED,
                    "holding: no valid command within " +
                        std::to_string(gate_.watchdog().limit_us() / 1000) + " ms");
  } else {
    node_->SetState(service_heartbeat_t::STATE_RUNNING);
  }
}

}  // namespace msact::arm_bridge
