#include "services/arm_bridge/emulated_servo_chain.h"

#include <algorithm>
#include <stdexcept>

namespace msact::dxl {
namespace {

constexpr uint8_t kErrInstruction = static_cast<uint8_t>(StatusError::kInstructionError);
constexpr uint8_t kErrCrc = static_cast<uint8_t>(StatusError::kCrcError);
constexpr uint8_t kErrLength = static_cast<uint8_t>(StatusError::kDataLengthError);

}  // namespace

EmulatedServoChain::EmulatedServoChain(const std::vector<EmulatedServoSpec>& servos) {
  slots_.reserve(servos.size());
  for (const EmulatedServoSpec& spec : servos) {
    for (const Slot& slot : slots_) {
      if (slot.spec.id == spec.id) {
        throw std::invalid_argument("EmulatedServoChain: duplicate ID " + std::to_string(spec.id));
      }
    }
    slots_.push_back(Slot{spec, EmulatedServo(spec)});
  }
}

EmulatedServoChain::Slot* EmulatedServoChain::Primary(uint8_t id) {
  for (Slot& slot : slots_) {
    if (slot.plugged && slot.servo.id() == id) return &slot;
  }
  return nullptr;
}

const EmulatedServoChain::Slot* EmulatedServoChain::Find(uint8_t id) const {
  for (const Slot& slot : slots_) {
    if (slot.spec.id == id) return &slot;
  }
  return nullptr;
}

void EmulatedServoChain::AdvanceLocked(int64_t now_ns) {
  if (last_ns_ < 0) last_ns_ = now_ns;
  // Sub-steps of at most 1 ms keep the lag model stable whatever the caller's rate.
  while (now_ns > last_ns_) {
    const int64_t step_ns = std::min<int64_t>(now_ns - last_ns_, 1'000'000);
    for (Slot& slot : slots_) {
      if (slot.plugged) slot.servo.Step(step_ns * 1e-9);
    }
    last_ns_ += step_ns;
  }
}

void EmulatedServoChain::AdvanceTo(int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  AdvanceLocked(now_ns);
}

int EmulatedServoChain::baud_rate() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return slots_.empty() ? 0 : slots_.front().servo.baud_rate();
}

void EmulatedServoChain::Answer(Slot* slot, uint8_t error, const std::vector<uint8_t>& data,
                                ReplyKind kind, std::vector<Reply>* replies) {
  // Status Return Level: 0 answers Ping only, 1 also Read, 2 everything.
  const uint8_t level = slot->servo.status_return_level();
  if (kind != ReplyKind::kPing && (level == 0 || (level == 1 && kind != ReplyKind::kRead))) {
    return;
  }
  if (slot->drop_replies > 0) {
    --slot->drop_replies;
    return;
  }
  Reply reply{EncodeStatus(slot->servo.id(), slot->servo.StatusErrorByte(error), data),
              slot->servo.return_delay_us()};
  if (slot->corrupt_replies > 0) {
    --slot->corrupt_replies;
    reply.bytes.back() ^= 0x5A;
  }
  replies->push_back(std::move(reply));
}

void EmulatedServoChain::WriteToAll(uint8_t target_id, uint16_t address, const uint8_t* data,
                                    size_t length, Slot* primary_answers,
                                    std::vector<Reply>* replies) {
  // The servo whose ID matches executes and answers; servos whose secondary ID matches execute
  // silently (RAM area only); the broadcast ID reaches everyone, and nobody answers it.
  for (Slot& slot : slots_) {
    if (!slot.plugged) continue;
    const bool primary = target_id == kBroadcastId || slot.servo.id() == target_id;
    const uint8_t secondary = slot.servo.secondary_id();
    const bool shadow = !primary && secondary <= kMaxServoId && secondary == target_id;
    if (!primary && !shadow) continue;
    const uint8_t error = slot.servo.Write(address, data, length, shadow);
    if (primary && &slot == primary_answers) Answer(&slot, error, {}, ReplyKind::kOther, replies);
  }
}

std::vector<EmulatedServoChain::Reply> EmulatedServoChain::Handle(const Packet& packet,
                                                                  int64_t now_ns) {
  std::lock_guard<std::mutex> lock(mutex_);
  AdvanceLocked(now_ns);
  ++instructions_;
  std::vector<Reply> replies;
  const auto instruction = static_cast<Instruction>(packet.instruction);
  const std::vector<uint8_t>& p = packet.params;
  Slot* target = packet.id == kBroadcastId ? nullptr : Primary(packet.id);

  switch (instruction) {
    case Instruction::kPing: {
      auto pong = [&](Slot* slot) {
        std::vector<uint8_t> data;
        slot->servo.Read(address::kModelNumber, 2, &data);
        data.push_back(slot->servo.firmware_version());
        Answer(slot, 0, data, ReplyKind::kPing, &replies);
      };
      if (packet.id == kBroadcastId) {
        std::vector<Slot*> all;
        for (Slot& slot : slots_) {
          if (slot.plugged) all.push_back(&slot);
        }
        std::sort(all.begin(), all.end(),
                  [](Slot* x, Slot* y) { return x->servo.id() < y->servo.id(); });
        for (Slot* slot : all) pong(slot);
      } else if (target != nullptr) {
        pong(target);
      }
      break;
    }
    case Instruction::kRead: {
      if (target == nullptr) break;  // broadcast or secondary ID: no status
      if (p.size() != 4) {
        Answer(target, kErrLength, {}, ReplyKind::kRead, &replies);
        break;
      }
      std::vector<uint8_t> data;
      const uint8_t error = target->servo.Read(static_cast<uint16_t>(ReadLe(&p[0], 2)),
                                               static_cast<uint16_t>(ReadLe(&p[2], 2)), &data);
      Answer(target, error, error == 0 ? data : std::vector<uint8_t>{}, ReplyKind::kRead, &replies);
      break;
    }
    case Instruction::kWrite: {
      if (p.size() < 3) {
        if (target != nullptr) Answer(target, kErrLength, {}, ReplyKind::kOther, &replies);
        break;
      }
      WriteToAll(packet.id, static_cast<uint16_t>(ReadLe(&p[0], 2)), p.data() + 2, p.size() - 2,
                 target, &replies);
      break;
    }
    case Instruction::kRegWrite: {
      if (target == nullptr || p.size() < 3) break;
      registered_[target->servo.id()] = {static_cast<uint16_t>(ReadLe(&p[0], 2)),
                                         std::vector<uint8_t>(p.begin() + 2, p.end())};
      Answer(target, 0, {}, ReplyKind::kOther, &replies);
      break;
    }
    case Instruction::kAction: {
      for (Slot& slot : slots_) {
        if (!slot.plugged || (packet.id != kBroadcastId && slot.servo.id() != packet.id)) continue;
        const auto it = registered_.find(slot.servo.id());
        uint8_t error = kErrInstruction;
        if (it != registered_.end()) {
          error = slot.servo.Write(it->second.first, it->second.second.data(),
                                   it->second.second.size());
          registered_.erase(it);
        }
        if (&slot == target) Answer(&slot, error, {}, ReplyKind::kOther, &replies);
      }
      break;
    }
    case Instruction::kReboot: {
      if (target == nullptr) break;
      Answer(target, 0, {}, ReplyKind::kOther, &replies);
      target->servo.Reboot();
      break;
    }
    case Instruction::kSyncRead: {
      if (packet.id != kBroadcastId || p.size() < 5) break;
      const auto address = static_cast<uint16_t>(ReadLe(&p[0], 2));
      const auto length = static_cast<uint16_t>(ReadLe(&p[2], 2));
      for (size_t i = 4; i < p.size(); ++i) {
        Slot* slot = Primary(p[i]);
        if (slot == nullptr) continue;  // absent: its slot on the wire stays silent
        std::vector<uint8_t> data;
        const uint8_t error = slot->servo.Read(address, length, &data);
        Answer(slot, error, error == 0 ? data : std::vector<uint8_t>{}, ReplyKind::kRead, &replies);
      }
      break;
    }
    case Instruction::kSyncWrite: {
      if (packet.id != kBroadcastId || p.size() < 4) break;
      const auto address = static_cast<uint16_t>(ReadLe(&p[0], 2));
      const auto length = static_cast<uint16_t>(ReadLe(&p[2], 2));
      if (length == 0 || (p.size() - 4) % (length + 1u) != 0) break;
      for (size_t i = 4; i + 1 + length <= p.size(); i += length + 1u) {
        WriteToAll(p[i], address, &p[i + 1], length, nullptr, &replies);
      }
      break;
    }
    case Instruction::kBulkRead: {
      if (packet.id != kBroadcastId || p.size() % 5 != 0) break;
      for (size_t i = 0; i < p.size(); i += 5) {
        Slot* slot = Primary(p[i]);
        if (slot == nullptr) continue;
        std::vector<uint8_t> data;
        const uint8_t error = slot->servo.Read(static_cast<uint16_t>(ReadLe(&p[i + 1], 2)),
                                               static_cast<uint16_t>(ReadLe(&p[i + 3], 2)), &data);
        Answer(slot, error, error == 0 ? data : std::vector<uint8_t>{}, ReplyKind::kRead, &replies);
      }
      break;
    }
    case Instruction::kBulkWrite: {
      if (packet.id != kBroadcastId) break;
      size_t i = 0;
      while (i + 5 <= p.size()) {
        const size_t length = ReadLe(&p[i + 3], 2);
        if (i + 5 + length > p.size()) break;
        WriteToAll(p[i], static_cast<uint16_t>(ReadLe(&p[i + 1], 2)), &p[i + 5], length, nullptr,
                   &replies);
        i += 5 + length;
      }
      break;
    }
    default:
      if (target != nullptr) Answer(target, kErrInstruction, {}, ReplyKind::kOther, &replies);
      break;
  }
  return replies;
}

std::vector<EmulatedServoChain::Reply> EmulatedServoChain::HandleCorrupted(uint8_t id) {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<Reply> replies;
  Slot* target = Primary(id);
  if (target != nullptr) Answer(target, kErrCrc, {}, ReplyKind::kOther, &replies);
  return replies;
}

void EmulatedServoChain::DropReplies(uint8_t id, int count) {
  Modify(id, [count](Slot& slot) { slot.drop_replies += count; });
}

void EmulatedServoChain::CorruptReplies(uint8_t id, int count) {
  Modify(id, [count](Slot& slot) { slot.corrupt_replies += count; });
}

void EmulatedServoChain::LatchHardwareError(uint8_t id, uint8_t bits) {
  Modify(id, [bits](Slot& slot) { slot.servo.LatchHardwareError(bits); });
}

void EmulatedServoChain::Unplug(uint8_t id) {
  Modify(id, [](Slot& slot) { slot.plugged = false; });
}

void EmulatedServoChain::Replug(uint8_t id) {
  Modify(id, [](Slot& slot) {
    if (slot.plugged) return;
    slot.plugged = true;
    slot.servo.Reboot();  // power-up: RAM defaults, torque off
  });
}

void EmulatedServoChain::SetObstacle(uint8_t id, std::optional<int32_t> tick) {
  Modify(id, [tick](Slot& slot) { slot.servo.SetObstacle(tick); });
}

void EmulatedServoChain::MoveByHand(uint8_t id, int32_t tick) {
  Modify(id, [tick](Slot& slot) { slot.servo.MoveByHand(tick); });
}

std::optional<int32_t> EmulatedServoChain::PresentPosition(uint8_t id) const {
  return Inspect(id, [](const EmulatedServo& s) { return s.present_position(); });
}
std::optional<int32_t> EmulatedServoChain::GoalPosition(uint8_t id) const {
  return Inspect(id, [](const EmulatedServo& s) { return s.goal_position(); });
}
std::optional<bool> EmulatedServoChain::TorqueEnabled(uint8_t id) const {
  return Inspect(id, [](const EmulatedServo& s) { return s.torque_enabled(); });
}
std::optional<OperatingMode> EmulatedServoChain::Mode(uint8_t id) const {
  return Inspect(id, [](const EmulatedServo& s) { return s.operating_mode(); });
}
std::optional<int32_t> EmulatedServoChain::CurrentLimit(uint8_t id) const {
  return Inspect(id, [](const EmulatedServo& s) { return s.current_limit(); });
}
std::optional<int32_t> EmulatedServoChain::PresentCurrent(uint8_t id) const {
  return Inspect(id, [](const EmulatedServo& s) { return s.present_current(); });
}
std::optional<uint8_t> EmulatedServoChain::HardwareError(uint8_t id) const {
  return Inspect(id, [](const EmulatedServo& s) { return s.hardware_error(); });
}

int64_t EmulatedServoChain::instructions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return instructions_;
}

}  // namespace msact::dxl
