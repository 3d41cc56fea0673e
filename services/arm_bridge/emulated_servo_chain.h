#pragma once

#include <cstdint>
#include <mutex>
#include <optional>
#include <vector>

#include "services/arm_bridge/emulated_servo.h"
#include "services/arm_bridge/protocol2.h"

namespace msact::dxl {

/// A chain of emulated servos on one bus: executes Protocol 2.0 instruction packets the way a
/// real daisy chain answers them (addressed servo, secondary IDs without replies, broadcast,
/// sync/bulk read replies in request order, Status Return Level), and injects faults.
/// EmulatedBusServer puts it behind a pseudo-terminal; tests may also call Handle() directly.
///
/// Thread-safe: every public method locks, so a test thread may inject faults or move a servo
/// "by hand" while the server thread answers the bridge.
class EmulatedServoChain {
 public:
  /// One reply packet and when it may start on the wire relative to the previous one.
  struct Reply {
    std::vector<uint8_t> bytes;
    int64_t return_delay_us = 0;
  };

  explicit EmulatedServoChain(const std::vector<EmulatedServoSpec>& servos);

  /// Advances every servo's motion model to `now_ns` (monotonic).
  void AdvanceTo(int64_t now_ns);
  /// Executes one instruction packet; returns the status packets in wire order.
  std::vector<Reply> Handle(const Packet& instruction, int64_t now_ns);
  /// An instruction that arrived with a bad CRC: the addressed servo answers CRC Error.
  std::vector<Reply> HandleCorrupted(uint8_t id);
  /// [bit/s] of the servos (all share the bus; the first servo's register decides).
  int baud_rate() const;

  // Fault injection (ids are physical servo IDs).
  void DropReplies(uint8_t id, int count);     ///< "no reply": the next `count` replies vanish
  void CorruptReplies(uint8_t id, int count);  ///< the next `count` replies have a bad CRC
  void LatchHardwareError(uint8_t id, uint8_t bits);  ///< e.g. hardware_error::kOverload
  void Unplug(uint8_t id);  ///< the servo loses power and bus: silent until Replug
  void Replug(uint8_t id);  ///< powers up again: RAM reset, torque off
  void SetObstacle(uint8_t id, std::optional<int32_t> tick);
  void MoveByHand(uint8_t id, int32_t tick);

  // Inspection.
  std::optional<int32_t> PresentPosition(uint8_t id) const;
  std::optional<int32_t> GoalPosition(uint8_t id) const;
  std::optional<bool> TorqueEnabled(uint8_t id) const;
  std::optional<OperatingMode> Mode(uint8_t id) const;
  std::optional<int32_t> CurrentLimit(uint8_t id) const;
  std::optional<int32_t> PresentCurrent(uint8_t id) const;
  std::optional<uint8_t> HardwareError(uint8_t id) const;
  int64_t instructions() const;

 private:
  struct Slot {
    EmulatedServoSpec spec;
    EmulatedServo servo;
    bool plugged = true;
    int drop_replies = 0;
    int corrupt_replies = 0;
  };
  Slot* Primary(uint8_t id);
  const Slot* Find(uint8_t id) const;
  // Applies `change` to the servo with physical ID `id` (if any), under the lock.
  template <typename F>
  void Modify(uint8_t id, F change) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (Slot& slot : slots_) {
      if (slot.spec.id == id) change(slot);
    }
  }
  // `read(servo)` of the servo with physical ID `id`, or nullopt for an unknown ID.
  template <typename F>
  auto Inspect(uint8_t id, F read) const
      -> std::optional<decltype(read(std::declval<const EmulatedServo&>()))> {
    std::lock_guard<std::mutex> lock(mutex_);
    const Slot* slot = Find(id);
    if (slot == nullptr) return std::nullopt;
    return read(slot->servo);
  }
  void AdvanceLocked(int64_t now_ns);
  enum class ReplyKind { kPing, kRead, kOther };
  // Appends the status packet of `slot` (respecting Status Return Level and injected faults).
  void Answer(Slot* slot, uint8_t error, const std::vector<uint8_t>& data, ReplyKind kind,
              std::vector<Reply>* replies);
  void WriteToAll(uint8_t target_id, uint16_t address, const uint8_t* data, size_t length,
                  Slot* primary_answers, std::vector<Reply>* replies);

  mutable std::mutex mutex_;
  std::vector<Slot> slots_;
  int64_t last_ns_ = -1;
  int64_t instructions_ = 0;
  std::map<uint8_t, std::pair<uint16_t, std::vector<uint8_t>>> registered_;  // Reg Write
};

}  // namespace msact::dxl
