#include "services/arm_bridge/dynamixel_bus.h"

#include <algorithm>

namespace msact::dxl {
namespace {

// Status packet bytes around the data: header (7), instruction, error, CRC (2), plus two bytes
// of allowance for stuffing.
constexpr size_t kStatusOverhead = 7 + 1 + 1 + 2 + 2;
constexpr size_t kReadChunk = 512;

}  // namespace

const char* CommResultName(CommResult result) {
  switch (result) {
    case CommResult::kOk:
      return "ok";
    case CommResult::kTimeout:
      return "no reply (timeout)";
    case CommResult::kCrcError:
      return "reply with a bad CRC";
    case CommResult::kCorrupt:
      return "corrupted reply";
    case CommResult::kPortError:
      return "serial port error";
  }
  return "unknown";
}

bool MultiReadResult::all_ok() const {
  return std::all_of(replies.begin(), replies.end(), [](const Reply& r) { return r.ok(); });
}

const Reply* MultiReadResult::Find(uint8_t id) const {
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == id) return &replies[i];
  }
  return nullptr;
}

DynamixelBus::DynamixelBus(SerialLink* link, const BusOptions& options, Clock* clock)
    : link_(link), options_(options), clock_(clock) {}

int64_t DynamixelBus::WireTimeUs(size_t bytes) const {
  return static_cast<int64_t>(bytes) * 10 * 1'000'000 / std::max(1, link_->baud_rate());
}

int64_t DynamixelBus::DeadlineFor(size_t request_bytes,
                                  const std::vector<Expected>& expected) const {
  int64_t total_us = WireTimeUs(request_bytes) + options_.timeout_margin_us;
  for (const Expected& e : expected) {
    total_us += options_.return_delay_us + WireTimeUs(kStatusOverhead + e.data_size);
  }
  return clock_->MonotonicNs() + total_us * 1000;
}

bool DynamixelBus::Send(const std::vector<uint8_t>& packet) {
  ++counters_.transactions;
  counters_.bytes_sent += static_cast<int64_t>(packet.size());
  if (!link_->Write(packet.data(), packet.size())) {
    ++counters_.port_errors;
    return false;
  }
  return true;
}

std::vector<Reply> DynamixelBus::Receive(const std::vector<Expected>& expected,
                                         int64_t deadline_ns) {
  std::vector<Reply> replies(expected.size());
  std::vector<bool> done(expected.size(), false);
  size_t remaining = expected.size();
  uint8_t buffer[kReadChunk];
  bool port_failed = false;
  while (remaining > 0) {
    Packet packet;
    const PacketParser::Event event = parser_.Next(&packet);
    if (event == PacketParser::Event::kNeedMore) {
      const int64_t left_us = (deadline_ns - clock_->MonotonicNs()) / 1000;
      if (left_us <= 0) break;
      const ssize_t n = link_->Read(buffer, sizeof(buffer), left_us);
      if (n < 0) {
        ++counters_.port_errors;
        port_failed = true;
        break;
      }
      counters_.bytes_received += n;
      parser_.Feed(buffer, static_cast<size_t>(n));
      continue;
    }
    size_t index = expected.size();
    for (size_t i = 0; i < expected.size(); ++i) {
      if (!done[i] && expected[i].id == packet.id) {
        index = i;
        break;
      }
    }
    if (event == PacketParser::Event::kCrcError) {
      ++counters_.crc_errors;
      if (index < expected.size()) replies[index].result = CommResult::kCrcError;
      continue;  // the servo may still be followed by others; keep listening
    }
    if (event == PacketParser::Event::kMalformed || !packet.is_status() ||
        index == expected.size()) {
      ++counters_.corrupt;  // noise, an unexpected ID, or an instruction echo
      continue;
    }
    Reply& reply = replies[index];
    done[index] = true;
    --remaining;
    if (packet.params.size() != expected[index].data_size) {
      ++counters_.corrupt;
      reply.result = CommResult::kCorrupt;
      continue;
    }
    reply.result = CommResult::kOk;
    reply.error = packet.error;
    reply.data = std::move(packet.params);
  }
  for (size_t i = 0; i < expected.size(); ++i) {
    if (done[i]) continue;
    if (port_failed) {
      replies[i].result = CommResult::kPortError;
    } else if (replies[i].result == CommResult::kTimeout) {
      ++counters_.timeouts;
    }
  }
  return replies;
}

Reply DynamixelBus::Transact(const std::vector<uint8_t>& packet, uint8_t id,
                             size_t reply_data_size) {
  Reply reply;
  for (int attempt = 0; attempt <= options_.retries; ++attempt) {
    if (attempt > 0) ++counters_.retries;
    link_->DiscardInput();
    parser_.Clear();
    if (!Send(packet)) {
      reply.result = CommResult::kPortError;
      return reply;
    }
    if (id == kBroadcastId) {
      reply.result = CommResult::kOk;
      return reply;
    }
    const std::vector<Expected> expected = {{id, reply_data_size}};
    reply = Receive(expected, DeadlineFor(packet.size(), expected))[0];
    if (reply.ok() || reply.result == CommResult::kPortError) return reply;
  }
  return reply;
}

Reply DynamixelBus::Ping(uint8_t id, PingInfo* info) {
  Reply reply = Transact(PingPacket(id), id, 3);
  if (reply.ok() && info != nullptr) {
    info->id = id;
    info->model_number = static_cast<uint16_t>(ReadLe(reply.data.data(), 2));
    info->firmware_version = reply.data[2];
  }
  return reply;
}

std::vector<PingInfo> DynamixelBus::Scan() {
  link_->DiscardInput();
  parser_.Clear();
  const std::vector<uint8_t> packet = PingPacket(kBroadcastId);
  std::vector<PingInfo> found;
  if (!Send(packet)) return found;
  // Every ID may answer, one after the other; listen for as long as all of them would take.
  // Servos left at the factory Return Delay Time (500 us) are slower than ALOHA's (0).
  constexpr int64_t kFactoryReturnDelayUs = 500;
  const int64_t per_servo_us =
      std::max(options_.return_delay_us, kFactoryReturnDelayUs) + WireTimeUs(kStatusOverhead + 3);
  const int64_t deadline =
      clock_->MonotonicNs() +
      (WireTimeUs(packet.size()) + options_.timeout_margin_us + (kMaxServoId + 1) * per_servo_us) *
          1000;
  uint8_t buffer[kReadChunk];
  while (true) {
    Packet reply;
    const PacketParser::Event event = parser_.Next(&reply);
    if (event == PacketParser::Event::kPacket && reply.is_status() && reply.params.size() == 3) {
      found.push_back(
          {reply.id, static_cast<uint16_t>(ReadLe(reply.params.data(), 2)), reply.params[2]});
      continue;
    }
    if (event != PacketParser::Event::kNeedMore) continue;
    const int64_t left_us = (deadline - clock_->MonotonicNs()) / 1000;
    if (left_us <= 0) break;
    const ssize_t n = link_->Read(buffer, sizeof(buffer), left_us);
    if (n < 0) break;
    parser_.Feed(buffer, static_cast<size_t>(n));
  }
  std::sort(found.begin(), found.end(),
            [](const PingInfo& a, const PingInfo& b) { return a.id < b.id; });
  return found;
}

Reply DynamixelBus::Read(uint8_t id, uint16_t address, uint16_t length) {
  return Transact(ReadPacket(id, address, length), id, length);
}

Reply DynamixelBus::Write(uint8_t id, uint16_t address, const std::vector<uint8_t>& data) {
  return Transact(WritePacket(id, address, data), id, 0);
}

Reply DynamixelBus::Write1(uint8_t id, uint16_t address, uint8_t value) {
  return Write(id, address, {value});
}

Reply DynamixelBus::Write2(uint8_t id, uint16_t address, uint16_t value) {
  std::vector<uint8_t> data;
  AppendLe(&data, value, 2);
  return Write(id, address, data);
}

Reply DynamixelBus::Reboot(uint8_t id) { return Transact(RebootPacket(id), id, 0); }

bool DynamixelBus::SyncWrite(uint16_t address, uint16_t length,
                             const std::vector<std::pair<uint8_t, std::vector<uint8_t>>>& id_data) {
  return Send(SyncWritePacket(address, length, id_data));
}

bool DynamixelBus::StartSyncRead(uint16_t address, uint16_t length,
                                 const std::vector<uint8_t>& ids) {
  link_->DiscardInput();
  parser_.Clear();
  const std::vector<uint8_t> packet = SyncReadPacket(address, length, ids);
  pending_address_ = address;
  pending_length_ = length;
  pending_ids_ = ids;
  pending_request_bytes_ = packet.size();
  pending_sent_ns_ = clock_->MonotonicNs();
  pending_sent_ok_ = Send(packet);
  return pending_sent_ok_;
}

MultiReadResult DynamixelBus::FinishSyncRead() {
  MultiReadResult result;
  result.ids = pending_ids_;
  if (!pending_sent_ok_) {
    result.replies.assign(result.ids.size(), Reply{CommResult::kPortError, 0, {}});
    return result;
  }
  std::vector<Expected> expected;
  for (uint8_t id : pending_ids_) expected.push_back({id, pending_length_});
  // The deadline counts from when the request went out, not from now: the other buses' replies
  // were collected meanwhile.
  int64_t total_us = WireTimeUs(pending_request_bytes_) + options_.timeout_margin_us;
  for (const Expected& e : expected) {
    total_us += options_.return_delay_us + WireTimeUs(kStatusOverhead + e.data_size);
  }
  result.replies = Receive(expected, pending_sent_ns_ + total_us * 1000);
  RetryMissing(pending_address_, pending_length_, &result);
  return result;
}

void DynamixelBus::RetryMissing(uint16_t address, uint16_t length, MultiReadResult* result) {
  for (int attempt = 0; attempt < options_.retries; ++attempt) {
    std::vector<uint8_t> missing;
    for (size_t i = 0; i < result->ids.size(); ++i) {
      const CommResult r = result->replies[i].result;
      if (r == CommResult::kPortError) return;
      if (r != CommResult::kOk) missing.push_back(result->ids[i]);
    }
    if (missing.empty()) return;
    ++counters_.retries;
    link_->DiscardInput();
    parser_.Clear();
    const std::vector<uint8_t> packet = SyncReadPacket(address, length, missing);
    if (!Send(packet)) return;
    std::vector<Expected> expected;
    for (uint8_t id : missing) expected.push_back({id, length});
    const std::vector<Reply> replies = Receive(expected, DeadlineFor(packet.size(), expected));
    for (size_t m = 0; m < missing.size(); ++m) {
      for (size_t i = 0; i < result->ids.size(); ++i) {
        if (result->ids[i] == missing[m]) result->replies[i] = replies[m];
      }
    }
  }
}

MultiReadResult DynamixelBus::SyncRead(uint16_t address, uint16_t length,
                                       const std::vector<uint8_t>& ids) {
  StartSyncRead(address, length, ids);
  return FinishSyncRead();
}

MultiReadResult DynamixelBus::BulkRead(const std::vector<BulkReadItem>& items) {
  MultiReadResult result;
  std::vector<Expected> expected;
  for (const BulkReadItem& item : items) {
    result.ids.push_back(item.id);
    expected.push_back({item.id, item.length});
  }
  for (int attempt = 0; attempt <= options_.retries; ++attempt) {
    if (attempt > 0) ++counters_.retries;
    link_->DiscardInput();
    parser_.Clear();
    const std::vector<uint8_t> packet = BulkReadPacket(items);
    if (!Send(packet)) {
      result.replies.assign(items.size(), Reply{CommResult::kPortError, 0, {}});
      return result;
    }
    result.replies = Receive(expected, DeadlineFor(packet.size(), expected));
    if (result.all_ok()) break;
  }
  return result;
}

}  // namespace msact::dxl
