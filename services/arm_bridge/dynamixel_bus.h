#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "services/arm_bridge/protocol2.h"
#include "services/arm_bridge/serial_port.h"
#include "services/common/clock.h"

namespace msact::dxl {

/// Outcome of one transaction on the bus (independent of what the servo said in its error
/// byte, which travels in Reply::error).
enum class CommResult {
  kOk,
  kTimeout,    ///< no (complete) reply before the deadline: servo absent, unplugged, wrong baud
  kCrcError,   ///< a reply arrived with a bad CRC
  kCorrupt,    ///< a reply with an impossible layout or the wrong length
  kPortError,  ///< the serial port failed (adapter unplugged)
};
const char* CommResultName(CommResult result);

/// One servo's answer.
struct Reply {
  CommResult result = CommResult::kTimeout;
  uint8_t error = 0;          ///< the status packet's error byte (see DescribeStatusError)
  std::vector<uint8_t> data;  ///< read data (read, sync read, bulk read, ping)
  bool ok() const { return result == CommResult::kOk; }
  /// The servo processed the instruction without a processing error (the alert bit may be
  /// set: a latched hardware error does not stop reads).
  bool accepted() const { return ok() && (error & 0x7F) == 0; }
  bool alert() const { return ok() && (error & kAlertBit) != 0; }
};

struct PingInfo {
  uint8_t id = 0;
  uint16_t model_number = 0;
  uint8_t firmware_version = 0;
};

struct BusOptions {
  /// Extra attempts after a failed transaction (timeout or bad CRC). Sync reads retry only the
  /// servos that did not answer.
  int retries = 1;
  /// [us] added to the computed wire time of a transaction before it times out: USB latency
  /// (FTDI latency timer 1 ms, USB frames) and scheduling.
  int64_t timeout_margin_us = 3000;
  /// [us] the servos' Return Delay Time (ALOHA sets it to 0; the factory default is 500 us).
  int64_t return_delay_us = 0;
};

/// Totals since construction, reported in the heartbeat.
struct BusCounters {
  int64_t transactions = 0;
  int64_t timeouts = 0;  ///< servo replies that never came
  int64_t crc_errors = 0;
  int64_t corrupt = 0;
  int64_t retries = 0;
  int64_t port_errors = 0;
  int64_t bytes_sent = 0;
  int64_t bytes_received = 0;
};

/// The result of a sync (or bulk) read, one Reply per requested ID in request order.
struct MultiReadResult {
  std::vector<uint8_t> ids;
  std::vector<Reply> replies;
  bool all_ok() const;
  const Reply* Find(uint8_t id) const;
};

/// Protocol 2.0 transactions on one bus: builds instruction packets, sends them, waits for and
/// decodes the status packets with a deadline computed from the wire time at the link's baud
/// rate, and retries. Knows nothing of arms or joints (see DynamixelArm).
///
/// Sync reads come in two halves (StartSyncRead / FinishSyncRead) so that one thread can make
/// several buses — one U2D2 per arm — transmit at the same time.
///
/// The link and the clock are borrowed and must outlive the bus. Not thread-safe. Never throws
/// for bus trouble: every failure is a CommResult and a counter.
class DynamixelBus {
 public:
  DynamixelBus(SerialLink* link, const BusOptions& options, Clock* clock = &DefaultClock());
  DynamixelBus(const DynamixelBus&) = delete;
  DynamixelBus& operator=(const DynamixelBus&) = delete;

  Reply Ping(uint8_t id, PingInfo* info = nullptr);
  /// Broadcast ping: every servo on the bus, in ID order.
  std::vector<PingInfo> Scan();
  Reply Read(uint8_t id, uint16_t address, uint16_t length);
  /// Write to one servo and wait for its status. To the broadcast ID nobody answers: the reply
  /// is kOk once the packet is sent.
  Reply Write(uint8_t id, uint16_t address, const std::vector<uint8_t>& data);
  Reply Write1(uint8_t id, uint16_t address, uint8_t value);
  Reply Write2(uint8_t id, uint16_t address, uint16_t value);
  /// Reboot clears a latched hardware error (and turns torque off).
  Reply Reboot(uint8_t id);

  /// Sync write: no replies; returns false only when the port fails.
  bool SyncWrite(uint16_t address, uint16_t length,
                 const std::vector<std::pair<uint8_t, std::vector<uint8_t>>>& id_data);

  bool StartSyncRead(uint16_t address, uint16_t length, const std::vector<uint8_t>& ids);
  MultiReadResult FinishSyncRead();
  MultiReadResult SyncRead(uint16_t address, uint16_t length, const std::vector<uint8_t>& ids);
  MultiReadResult BulkRead(const std::vector<BulkReadItem>& items);

  /// [us] time `bytes` take on the wire (10 bits per byte).
  int64_t WireTimeUs(size_t bytes) const;
  const BusCounters& counters() const { return counters_; }
  SerialLink* link() { return link_; }
  const BusOptions& options() const { return options_; }

 private:
  struct Expected {
    uint8_t id;
    size_t data_size;  // bytes of data in the reply
  };
  bool Send(const std::vector<uint8_t>& packet);
  // Receives one status packet from each of `expected` (in any order) until `deadline_ns`.
  std::vector<Reply> Receive(const std::vector<Expected>& expected, int64_t deadline_ns);
  int64_t DeadlineFor(size_t request_bytes, const std::vector<Expected>& expected) const;
  Reply Transact(const std::vector<uint8_t>& packet, uint8_t id, size_t reply_data_size);
  // Re-reads, one sync read per retry, the servos of `result` that did not answer.
  void RetryMissing(uint16_t address, uint16_t length, MultiReadResult* result);

  SerialLink* link_;
  BusOptions options_;
  Clock* clock_;
  PacketParser parser_;
  BusCounters counters_;
  // The sync read in flight between StartSyncRead and FinishSyncRead.
  uint16_t pending_address_ = 0;
  uint16_t pending_length_ = 0;
  std::vector<uint8_t> pending_ids_;
  size_t pending_request_bytes_ = 0;
  int64_t pending_sent_ns_ = 0;
  bool pending_sent_ok_ = false;
};

}  // namespace msact::dxl
