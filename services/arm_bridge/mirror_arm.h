#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "services/arm_bridge/arm_interface.h"
#include "services/common/clock.h"
#include "services/common/robot_spec.h"

namespace msact::arm_bridge {

struct MirrorArmOptions {
  /// [s] first-order lag of the joints behind their goal (63% of a step after this long), about
  /// what the XM/XL servos' position loops show at ALOHA's gains.
  double lag_s = 0.03;
  /// Consecutive failed reads before an unplugged arm faults (as ArmOptions).
  int fault_after_missed_reads = 3;
  /// Consecutive good reads after a communication fault before Recover() is allowed.
  int recover_after_good_reads = 25;
};

/// An arm that exists only in this process: the goals written become its state through a
/// first-order lag on the injected clock, as ros2_control's mock GenericSystem mirrors commands
/// into states. With a FakeClock the bridge's loop runs deterministically and in milliseconds
/// (its safety tests); `msact-arm-bridge run --bus mirror` runs the bridge with no servos at
/// all. A test can unplug it or latch a hardware fault, and the arm then behaves as
/// DynamixelArm does: reads fail and it faults after `fault_after_missed_reads`, writes are
/// refused while faulted, Recover() works once it answers again, a hardware fault needs
/// RebootFaultedServos().
///
/// The spec, robot config and clock are borrowed and must outlive the arm. Not thread-safe.
class MirrorArm final : public ArmInterface {
 public:
  /// Powers up at `joint_rad` [rad, servo angles; gripper too], torque off.
  MirrorArm(std::string name, ArmRole role, const ArmHardwareSpec* spec, const RobotConfig* robot,
            Clock* clock, const std::array<double, aloha::kJointsPerArm>& joint_rad,
            const MirrorArmOptions& options = {});

  bool Configure() override;
  bool Activate() override;
  [[nodiscard]] bool Deactivate() override;
  bool StartRead() override { return true; }
  /// Advances the joints toward their goal by the time since the last read.
  bool FinishRead() override;
  bool Write(const std::array<double, aloha::kJointsPerArm>& command) override;
  bool recoverable() const override;
  bool Recover() override;
  bool RebootFaultedServos() override;

  const std::string& name() const override { return name_; }
  ArmRole role() const override { return codec_.role(); }
  const ArmCodec& codec() const override { return codec_; }
  const ArmState& state() const override { return state_; }
  bool hardware_fault() const override { return hardware_fault_; }
  const std::string& fault() const override { return fault_; }
  const std::string& last_error() const override { return last_error_; }
  bool active() const override { return active_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }
  const dxl::BusCounters& bus_counters() const override { return counters_; }

  /// The arm stops answering (a cable pulled) until Replug().
  void Unplug() { plugged_ = false; }
  void Replug() { plugged_ = true; }
  /// Latches a hardware fault with this description (an overload, say); torque goes off.
  void LatchHardwareFault(const std::string& detail);
  /// The goal last written [rad, servo angles].
  const std::array<double, aloha::kJointsPerArm>& goal_rad() const { return goal_rad_; }
  int64_t writes() const { return writes_; }

 private:
  bool Refuse(const std::string& error);

  std::string name_;
  ArmCodec codec_;
  Clock* clock_;
  MirrorArmOptions options_;
  std::array<double, aloha::kJointsPerArm> joint_rad_{};
  std::array<double, aloha::kJointsPerArm> goal_rad_{};
  ArmState state_;
  int64_t last_read_ns_ = -1;
  bool plugged_ = true;
  bool active_ = false;
  bool hardware_fault_ = false;
  int missed_reads_ = 0;
  int good_reads_since_fault_ = 0;
  int64_t writes_ = 0;
  std::string fault_;
  std::string last_error_;
  std::vector<std::string> warnings_;
  dxl::BusCounters counters_;
};

/// The arms of `msact-arm-bridge run --bus mirror` and of the bridge's loop tests: a MirrorArm
/// per follower, and per leader with `with_leaders`, as ArmRig holds DynamixelArms. Each powers
/// up at `power_up` [command units, ALOHA's 14-joint order; leaders take the same pose], or
/// without one at its role's safe pose (where a rig's arms rest before start-up).
///
/// The config, robot config and clock are borrowed and must outlive the rig.
class MirrorRig {
 public:
  MirrorRig(const ArmBridgeConfig* config, const RobotConfig* robot, bool with_leaders,
            Clock* clock, const std::optional<JointVector>& power_up = std::nullopt);
  /// nullptr for a leader of a rig without leaders.
  MirrorArm* arm(ArmRole role, aloha::Side side) const;

 private:
  std::array<std::array<std::unique_ptr<MirrorArm>, aloha::kNumArms>, 2> arms_;  // [role][side]
};

}  // namespace msact::arm_bridge
