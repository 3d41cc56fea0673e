#include "services/common/lcm_node.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>

#include "services/common/channels.h"

namespace msact {

std::string ResolveLcmUrl(const std::string& flag_url) {
  if (!flag_url.empty()) return flag_url;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  if (env != nullptr && *env != '\0') return env;
  return kDefaultLcmUrl;
}

std::string FitRecvBufferToHost(const std::string& url, int64_t rmem_max_bytes) {
  static const std::string kKey = "recv_buf_size=";
  if (rmem_max_bytes <= 0 || url.rfind("udpm://", 0) != 0) return url;
  const size_t query = url.find('?');
  size_t key = url.find(kKey, query == std::string::npos ? url.size() : query);
  while (key != std::string::npos && url[key - 1] != '?' && url[key - 1] != '&') {
    key = url.find(kKey, key + 1);
  }
  if (key == std::string::npos) return url;
  const size_t value = key + kKey.size();
  const size_t end = std::min(url.find('&', value), url.size());
  const std::string requested = url.substr(value, end - value);
  char* stop = nullptr;
  const long long bytes = std::strtoll(requested.c_str(), &stop, 10);
  if (stop == requested.c_str() || *stop != '\0' || bytes <= rmem_max_bytes) return url;
  return url.substr(0, value) + std::to_string(rmem_max_bytes) + url.substr(end);
}

int64_t HostRmemMaxBytes() {
  int64_t bytes = 0;
  std::ifstream("/proc/sys/net/core/rmem_max") >> bytes;
  return bytes;
}

LcmNode::LcmNode(const std::string& url, const std::string& service_name, Clock* clock)
    : url_(FitRecvBufferToHost(url, HostRmemMaxBytes())),
      service_name_(service_name),
      clock_(clock),
      lcm_(url_) {
  if (!lcm_.good()) {
    throw LcmError("LCM failed to start on '" + url +
                   "' (no multicast route? try deploy/setup-network, or "
                   "`ip route add 224.0.0.0/4 dev lo` on a machine without a network)");
  }
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  host_ = host;
  pid_ = static_cast<int>(getpid());
  start_utime_ = clock_->NowUtime();
  next_heartbeat_utime_ = start_utime_;
}

int LcmNode::HandleFor(int timeout_ms) {
  PublishHeartbeatIfDue();
  const int status = lcm_.handleTimeout(timeout_ms);
  if (status < 0) {
    ++errors_;
    return -1;
  }
  int handled = status > 0 ? 1 : 0;
  if (handled > 0) handled += Drain();
  PublishHeartbeatIfDue();
  return handled;
}

int LcmNode::Drain() {
  int handled = 0;
  while (lcm_.handleTimeout(0) > 0) ++handled;
  return handled;
}

void LcmNode::Spin(int poll_ms, const StopPredicate& should_stop) {
  while (!StopRequested(should_stop)) HandleFor(poll_ms);
}

void LcmNode::SetState(int8_t state, const std::string& detail) {
  state_ = state;
  state_detail_ = detail;
}

void LcmNode::SetMetric(const std::string& name, double value) {
  for (auto& [key, stored] : metrics_) {
    if (key == name) {
      stored = value;
      return;
    }
  }
  metrics_.emplace_back(name, value);
}

ChannelCounters LcmNode::counters(const std::string& channel) const {
  const auto it = counters_.find(channel);
  return it == counters_.end() ? ChannelCounters{} : it->second;
}

ChannelCounters LcmNode::totals() const {
  ChannelCounters total;
  for (const auto& [channel, c] : counters_) {
    total.received += c.received;
    total.dropped += c.dropped;
    total.invalid += c.invalid;
    total.errors += c.errors;
  }
  total.errors += errors_;
  return total;
}

service_heartbeat_t LcmNode::MakeHeartbeat() const {
  service_heartbeat_t msg;
  msg.utime = clock_->NowUtime();
  msg.seq = heartbeat_seq_;
  msg.service = service_name_;
  msg.host = host_;
  msg.pid = pid_;
  msg.state = state_;
  msg.state_detail = state_detail_;
  msg.uptime_us = msg.utime - start_utime_;
  const ChannelCounters total = totals();
  msg.received = total.received;
  msg.dropped = total.dropped;
  msg.invalid = total.invalid;
  msg.errors = total.errors;
  for (const auto& [channel, c] : counters_) {
    msg.channel_names.push_back(channel);
    msg.channel_received.push_back(c.received);
    msg.channel_dropped.push_back(c.dropped);
    msg.channel_invalid.push_back(c.invalid);
  }
  msg.num_channels = static_cast<int32_t>(msg.channel_names.size());
  for (const auto& [name, value] : metrics_) {
    msg.metric_names.push_back(name);
    msg.metric_values.push_back(value);
  }
  msg.num_metrics = static_cast<int32_t>(msg.metric_names.size());
  return msg;
}

void LcmNode::PublishHeartbeat() {
  const service_heartbeat_t msg = MakeHeartbeat();
  ++heartbeat_seq_;
  PublishAsIs(kHeartbeatChannel, msg);
}

void LcmNode::PublishHeartbeatIfDue() {
  const int64_t now = clock_->NowUtime();
  if (now < next_heartbeat_utime_) return;
  PublishHeartbeat();
  // Keep to the 1 Hz grid, but never burst after a long stall.
  next_heartbeat_utime_ += kHeartbeatPeriodUs;
  if (next_heartbeat_utime_ <= now) next_heartbeat_utime_ = now + kHeartbeatPeriodUs;
}

void LcmNode::ReportInvalid(const std::string& channel, const std::string& reason) {
  ++counters_[channel].invalid;
  int64_t suppressed = 0;
  if (invalid_log_[channel].ShouldLog(clock_->NowUtime(), &suppressed)) {
    spdlog::warn("dropped invalid message on {}: {} ({} more suppressed)", channel, reason,
                 suppressed);
  }
}

void LcmNode::ReportHandlerError(const std::string& channel, const std::string& what) {
  ++counters_[channel].errors;
  int64_t suppressed = 0;
  if (invalid_log_[channel].ShouldLog(clock_->NowUtime(), &suppressed)) {
    spdlog::error("handler for {} failed: {} ({} more suppressed)", channel, what, suppressed);
  }
}

}  // namespace msact
