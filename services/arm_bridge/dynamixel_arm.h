#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "services/arm_bridge/arm_config.h"
#include "services/arm_bridge/dynamixel_bus.h"
#include "services/common/clock.h"

namespace msact::arm_bridge {

/// The measured state of one arm in the units of the LCM 7-vector (see ArmCodec).
struct ArmState {
  int64_t utime = 0;  ///< [us since epoch] when the sync read went out
  std::array<double, aloha::kJointsPerArm> position{};   ///< [rad; gripper 0..1]
  std::array<double, aloha::kJointsPerArm> velocity{};   ///< [rad/s; gripper 1/s]
  std::array<double, aloha::kJointsPerArm> effort{};     ///< [N m; gripper mA]
  std::array<double, aloha::kJointsPerArm> joint_rad{};  ///< [rad] servo angles (gripper too)
  bool valid = false;                                    ///< at least one complete read so far
};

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
class DynamixelArm {
 public:
  DynamixelArm(std::string name, ArmRole role, const ArmHardwareSpec* spec,
               const RobotConfig* robot, dxl::DynamixelBus* bus, const ArmOptions& options,
               Clock* clock = &DefaultClock());
  DynamixelArm(const DynamixelArm&) = delete;
  DynamixelArm& operator=(const DynamixelArm&) = delete;

  /// Pings every servo (shadows included), checks the models, writes the operating modes and the
  /// gripper current limit where they differ (torque goes off only for those servos), reads the
  /// position limits. False with last_error() set when a servo is missing or refuses.
  bool Configure();
  /// Torque on: reads the present positions, makes them the goals, then enables torque.
  bool EnableTorque();
  /// Torque off on every servo. False with last_error() set when a servo did not confirm it (it
  /// may still hold its pose).
  [[nodiscard]] bool DisableTorque();

  bool StartRead();
  /// Completes the read started by StartRead; updates state() and the fault status. Returns
  /// true when every servo answered.
  bool FinishRead();
  bool Read() { return StartRead() && FinishRead(); }

  /// Writes goal positions given in LCM command units [rad; gripper normalised joint 0..1].
  /// Refused (false) while faulted or with torque off.
  bool WriteGoal(const std::array<double, aloha::kJointsPerArm>& command);

  /// True once a communication fault has cleared for `recover_after_good_reads` reads.
  bool recoverable() const;
  /// Re-configures and re-enables torque at the present pose; clears the fault on success.
  bool Recover();
  /// Reboots the servos with a latched hardware error, then Recover().
  bool RebootFaultedServos();

  const std::string& name() const { return name_; }
  ArmRole role() const { return role_; }
  const ArmCodec& codec() const { return codec_; }
  const ArmState& state() const { return state_; }
  bool faulted() const { return !fault_.empty(); }
  bool hardware_fault() const { return hardware_fault_; }
  const std::string& fault() const { return fault_; }
  const std::string& last_error() const { return last_error_; }
  bool torque_on() const { return torque_on_; }
  /// Model-number mismatches and similar findings of Configure() that do not stop the arm.
  const std::vector<std::string>& warnings() const { return warnings_; }
  /// Every physical servo ID, primaries first in joint order, then the shadows.
  const std::vector<uint8_t>& servo_ids() const { return ids_; }
  const dxl::BusCounters& bus_counters() const { return bus_->counters(); }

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
  int good_reads_since_fault_ = 0;
};

}  // namespace msact::arm_bridge
