#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "services/arm_bridge/arm_config.h"
#include "services/arm_bridge/arm_interface.h"
#include "services/arm_bridge/dynamixel_bus.h"
#include "services/common/clock.h"

namespace msact::arm_bridge {

struct ArmOptions {
  /// Consecutive failed reads (each already retried by the bus) before the arm faults.
  int fault_after_missed_reads = 3;
  /// Consecutive good reads after a communication fault before Recover() is allowed.
  int recover_after_good_reads = 25;
  /// [tick] how far a shadow servo may disagree with its primary before the arm faults
  /// (a slipped horn or a dead shadow would otherwise fight the primary).
  int32_t shadow_tolerance_ticks = 150;
};

/// One ALOHA arm on its own bus: the seven logical joints and their shadow servos. Configures
/// the servos (operating modes, gripper current limit), turns torque on without a jump (goal =
/// present position first), reads all servos with one sync read, writes goal positions with one
/// sync write (shadows follow through their Secondary ID), and watches for faults.
///
/// Faults: a servo that reports a hardware error (alert bit, then Hardware Error Status), stops
/// answering for `fault_after_missed_reads` reads, or whose shadow disagrees makes the arm
/// faulted: it stops writing goals (the servos hold their last goal) and fault() says why in
/// words. Communication faults may recover (Recover()); hardware errors stay latched until
/// RebootFaultedServos() (or a restart).
///
/// The specs, robot config, bus and clock are borrowed and must outlive the arm. Not
/// thread-safe. Never throws for servo trouble; returns false and sets fault()/last_error().
class DynamixelArm final : public ArmInterface {
 public:
  DynamixelArm(std::string name, ArmRole role, const ArmHardwareSpec* spec,
               const RobotConfig* robot, dxl::DynamixelBus* bus, const ArmOptions& options,
               Clock* clock = &DefaultClock());

  /// Pings every servo (shadows included), checks the models, writes the operating modes and the
  /// gripper current limit where they differ (torque goes off only for those servos), reads the
  /// position limits. False with last_error() set when a servo is missing or refuses.
  bool Configure() override;
  /// Torque on: reads the present positions, makes them the goals, then enables torque.
  bool Activate() override;
  /// Torque off on every servo.
  [[nodiscard]] bool Deactivate() override;

  /// One sync read of every servo.
  bool StartRead() override;
  bool FinishRead() override;
  bool Read() {
    StartRead();
    return FinishRead();
  }

  /// One sync write (shadows follow through their Secondary ID).
  bool Write(const std::array<double, aloha::kJointsPerArm>& command) override;

  /// True once a communication fault has cleared for `recover_after_good_reads` reads.
  bool recoverable() const override;
  bool Recover() override;
  /// Reboots the servos with a latched hardware error, then Recover().
  bool RebootFaultedServos() override;

  const std::string& name() const override { return name_; }
  ArmRole role() const override { return role_; }
  const ArmCodec& codec() const override { return codec_; }
  const ArmState& state() const override { return state_; }
  bool hardware_fault() const override { return hardware_fault_; }
  const std::string& fault() const override { return fault_; }
  const std::string& last_error() const override { return last_error_; }
  bool active() const override { return torque_on_; }
  /// Model-number mismatches and similar findings of Configure().
  const std::vector<std::string>& warnings() const override { return warnings_; }
  /// Every physical servo ID, primaries first in joint order, then the shadows.
  const std::vector<uint8_t>& servo_ids() const { return ids_; }
  const dxl::BusCounters& bus_counters() const override { return bus_->counters(); }

 private:
  std::string ServoName(uint8_t id) const;
  void SetFault(const std::string& detail, bool hardware);
  bool WriteEach(uint16_t address, uint8_t value, const std::vector<uint8_t>& ids);

  std::string name_;
  ArmRole role_;
  const ArmHardwareSpec* spec_;
  ArmCodec codec_;
  dxl::DynamixelBus* bus_;
  ArmOptions options_;
  Clock* clock_;
  std::vector<uint8_t> ids_;
  std::array<int32_t, aloha::kJointsPerArm> min_ticks_{};
  std::array<int32_t, aloha::kJointsPerArm> max_ticks_{};
  ArmState state_;
  std::string fault_;
  bool hardware_fault_ = false;
  std::vector<uint8_t> hardware_error_ids_;
  std::string last_error_;
  std::vector<std::string> warnings_;
  bool torque_on_ = false;
  int missed_reads_ = 0;
  int64_t read_sent_utime_ = 0;  // [us since epoch] of the read in progress
  int good_reads_since_fault_ = 0;
};

}  // namespace msact::arm_bridge
