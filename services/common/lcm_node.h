#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "msact/service_heartbeat_t.hpp"
#include "services/common/clock.h"
#include "services/common/lcm_wire_check.h"
#include "services/common/logging.h"
#include "services/common/message_validation.h"
#include "services/common/seq_tracker.h"
#include "services/common/stop_predicate.h"

namespace msact {

/// Thrown when LCM cannot be initialised (bad URL, no multicast route, socket errors).
class LcmError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The check every subscription applies, usable on bytes from elsewhere (an lcm-logger log):
/// the pre-decode wire check, decode, and Validate(). Fills `msg` and returns an empty string
/// when the bytes are a valid Msg, else returns the reason. Never throws.
template <typename Msg>
std::string DecodeChecked(const void* data, size_t size, Msg* msg) {
  std::string reason = CheckLcmWireFormat(Msg::getTypeName(), data, size);
  if (!reason.empty()) return reason;
  try {
    if (msg->decode(data, 0, static_cast<int>(size)) < 0) return "decode failed";
  } catch (const std::exception& error) {
    return std::string("decode failed: ") + error.what();
  }
  return Validate(*msg);
}

/// The default LCM URL: multicast on this host only (ttl=0) with a receive buffer large enough
/// for raw camera frames (docs/design.md §6).
inline constexpr const char* kDefaultLcmUrl =
    "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=16777216";

/// `flag_url` if non-empty, else $LCM_DEFAULT_URL if set, else kDefaultLcmUrl.
std::string ResolveLcmUrl(const std::string& flag_url);

/// `url` with its udpm `recv_buf_size` lowered to `rmem_max_bytes` (the host's
/// net.core.rmem_max) when it asks for more: the kernel grants no more anyway, and LCM then
/// printed a warning in every process. Other URLs, and a non-positive limit, pass unchanged.
std::string FitRecvBufferToHost(const std::string& url, int64_t rmem_max_bytes);

/// The host's net.core.rmem_max [bytes]; 0 when unknown.
int64_t HostRmemMaxBytes();

/// Per-channel message accounting, reported in the heartbeat.
struct ChannelCounters {
  int64_t received = 0;  ///< decoded, valid, handed to the handler
  int64_t dropped = 0;   ///< missing according to seq gaps
  int64_t invalid = 0;   ///< rejected by the wire check, decode or validation
  int64_t errors = 0;    ///< the handler threw
};

/// What the node knows about a delivered message besides its content.
struct ReceiveInfo {
  int64_t recv_utime = 0;  ///< [us since epoch] when LCM received it
  int64_t seq_gap = 0;     ///< messages skipped before this one (0 normally)
};

/// One process's LCM endpoint: owns the lcm::LCM, delivers only checked messages to typed
/// handlers, counts what it receives, and publishes SERVICE_HEARTBEAT at 1 Hz.
///
/// Every incoming message passes CheckLcmWireFormat (before decode), decode, and Validate();
/// one that fails is counted as invalid, logged at a limited rate and dropped — it never reaches
/// a handler. Handler exceptions are caught and counted as errors: nothing escapes into LCM's C
/// code.
///
/// Threading: handlers run on the thread that calls HandleFor()/Drain()/Spin(), in
/// subscription order (LCM's contract). All methods must be called from that one thread.
/// The clock is borrowed and must outlive the node.
class LcmNode {
 public:
  static constexpr int kDefaultQueueCapacity = 30;
  static constexpr int64_t kHeartbeatPeriodUs = 1'000'000;

  /// @throws LcmError when LCM cannot start on `url`.
  LcmNode(const std::string& url, const std::string& service_name, Clock* clock = &DefaultClock());
  LcmNode(const LcmNode&) = delete;
  LcmNode& operator=(const LcmNode&) = delete;

  /// Delivers valid `Msg`s on `channel` to `handler`. `queue_capacity` = 1 makes the channel
  /// "newest wins" at LCM level (LCM drops the newest when the queue is full, so services that
  /// need the newest keep their own one-slot buffer and drain often).
  template <typename Msg>
  void Subscribe(const std::string& channel,
                 std::function<void(const Msg&, const ReceiveInfo&)> handler,
                 int queue_capacity = kDefaultQueueCapacity);

  /// Stamps msg->seq from this node's per-channel counter and publishes. Returns false (and
  /// counts an error) when LCM fails to send.
  template <typename Msg>
  bool Publish(const std::string& channel, Msg* msg);
  /// Publishes exactly as given (the caller owns seq).
  template <typename Msg>
  bool PublishAsIs(const std::string& channel, const Msg& msg);

  /// Waits up to timeout_ms for messages, handles what arrived, publishes the heartbeat when
  /// due. Returns the number of messages handled, or -1 on an LCM error.
  int HandleFor(int timeout_ms);
  /// Handles every message already queued without blocking; returns how many.
  int Drain();
  /// Loops on HandleFor until `should_stop` says stop.
  void Spin(int poll_ms, const StopPredicate& should_stop);

  // Heartbeat content.
  void SetState(int8_t state, const std::string& detail = "");
  int8_t state() const { return state_; }
  void SetMetric(const std::string& name, double value);
  void CountError(int64_t count = 1) { errors_ += count; }
  /// Builds the heartbeat message from the current counters (also used by tests).
  service_heartbeat_t MakeHeartbeat() const;
  /// Publishes the heartbeat now.
  void PublishHeartbeat();

  ChannelCounters counters(const std::string& channel) const;
  ChannelCounters totals() const;
  const std::string& service_name() const { return service_name_; }
  const std::string& url() const { return url_; }
  lcm::LCM& lcm() { return lcm_; }
  Clock& clock() { return *clock_; }

 private:
  class SubscriptionBase {
   public:
    virtual ~SubscriptionBase() = default;
  };

  template <typename Msg>
  class TypedSubscription final : public SubscriptionBase {
   public:
    TypedSubscription(LcmNode* node, std::function<void(const Msg&, const ReceiveInfo&)> handler)
        : node_(node), handler_(std::move(handler)) {}
    void OnRaw(const lcm::ReceiveBuffer* buffer, const std::string& channel);

   private:
    LcmNode* node_;
    std::function<void(const Msg&, const ReceiveInfo&)> handler_;
    SeqTracker seq_;
  };

  void ReportInvalid(const std::string& channel, const std::string& reason);
  void ReportHandlerError(const std::string& channel, const std::string& what);
  void PublishHeartbeatIfDue();

  std::string url_;
  std::string service_name_;
  Clock* clock_;
  lcm::LCM lcm_;
  std::vector<std::unique_ptr<SubscriptionBase>> subscriptions_;
  std::map<std::string, ChannelCounters> counters_;
  std::map<std::string, int64_t> next_seq_;
  std::map<std::string, RateLimitedLog> invalid_log_;
  std::vector<std::pair<std::string, double>> metrics_;
  int8_t state_ = service_heartbeat_t::STATE_STARTING;
  std::string state_detail_;
  int64_t errors_ = 0;
  int64_t start_utime_ = 0;
  int64_t next_heartbeat_utime_ = 0;
  int64_t heartbeat_seq_ = 0;
  std::string host_;
  int pid_ = 0;
};

// ---------------------------------------------------------------------------------------------

template <typename Msg>
void LcmNode::Subscribe(const std::string& channel,
                        std::function<void(const Msg&, const ReceiveInfo&)> handler,
                        int queue_capacity) {
  auto subscription = std::make_unique<TypedSubscription<Msg>>(this, std::move(handler));
  lcm::Subscription* raw =
      lcm_.subscribe(channel, &TypedSubscription<Msg>::OnRaw, subscription.get());
  if (raw == nullptr) throw LcmError("cannot subscribe to " + channel);
  raw->setQueueCapacity(queue_capacity);
  counters_[channel];
  subscriptions_.push_back(std::move(subscription));
}

template <typename Msg>
void LcmNode::TypedSubscription<Msg>::OnRaw(const lcm::ReceiveBuffer* buffer,
                                            const std::string& channel) {
  Msg msg;
  const std::string reason = DecodeChecked(buffer->data, buffer->data_size, &msg);
  if (!reason.empty()) {
    node_->ReportInvalid(channel, reason);
    return;
  }
  ChannelCounters& counters = node_->counters_[channel];
  ReceiveInfo info{buffer->recv_utime, seq_.Observe(msg.seq)};
  counters.dropped += info.seq_gap;
  ++counters.received;
  try {
    handler_(msg, info);
  } catch (const std::exception& error) {
    node_->ReportHandlerError(channel, error.what());
  }
}

template <typename Msg>
bool LcmNode::Publish(const std::string& channel, Msg* msg) {
  msg->seq = next_seq_[channel]++;
  return PublishAsIs(channel, *msg);
}

template <typename Msg>
bool LcmNode::PublishAsIs(const std::string& channel, const Msg& msg) {
  if (lcm_.publish(channel, &msg) != 0) {
    ++errors_;
    return false;
  }
  return true;
}

}  // namespace msact
