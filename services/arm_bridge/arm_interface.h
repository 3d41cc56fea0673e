#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "services/arm_bridge/arm_config.h"
#include "services/arm_bridge/dynamixel_bus.h"

namespace msact::arm_bridge {

/// The measured state of one arm in the units of the LCM 7-vector (see ArmCodec).
struct ArmState {
  int64_t utime = 0;                                    ///< [us since epoch] when the read went out
  std::array<double, aloha::kJointsPerArm> position{};  ///< [rad; gripper 0..1]
  std::array<double, aloha::kJointsPerArm> velocity{};  ///< [rad/s; gripper 1/s]
  std::array<double, aloha::kJointsPerArm> effort{};    ///< [N m; gripper mA]
  std::array<double, aloha::kJointsPerArm> joint_rad{};  ///< [rad] servo angles (gripper too)
  bool valid = false;                                    ///< at least one complete read so far
};

/// One arm as the bridge's loop sees it, whatever moves it: the hardware interface of
/// ros2_control's split, with its lifecycle (configure, activate, deactivate) and its read and
/// write. The loop (ArmBridge) holds the safety and the modes; an implementation only talks to
/// its arm. DynamixelArm drives the real servos (a U2D2, or the emulated chains behind a pty,
/// by the same serial code); MirrorArm copies commands into its state with a lag, in process.
///
/// Never throws for arm trouble: calls return false and set fault() or last_error(). Not
/// thread-safe; not copyable.
class ArmInterface {
 public:
  ArmInterface() = default;
  ArmInterface(const ArmInterface&) = delete;
  ArmInterface& operator=(const ArmInterface&) = delete;
  virtual ~ArmInterface() = default;

  /// Checks the arm is all there and sets it up (modes, limits). False with last_error().
  virtual bool Configure() = 0;
  /// Torque on at the present pose (the present position becomes the goal: no jump).
  virtual bool Activate() = 0;
  /// Torque off. False with last_error() when the arm did not confirm it (it may still hold).
  [[nodiscard]] virtual bool Deactivate() = 0;

  /// Starts a read of every joint; FinishRead() completes it (the bridge starts every arm's
  /// read before finishing any, so that separate buses work in parallel). False when the
  /// request could not be sent (an unplugged adapter); FinishRead() must follow all the same,
  /// and counts it as a missed read.
  virtual bool StartRead() = 0;
  /// Updates state() and the fault status. True when the whole arm answered; state() and its
  /// utime change only then.
  virtual bool FinishRead() = 0;
  /// Goal positions in LCM command units [rad; gripper normalised joint 0..1]. Refused (false)
  /// while faulted or not active.
  virtual bool Write(const std::array<double, aloha::kJointsPerArm>& command) = 0;

  /// True once a communication fault has cleared long enough to try Recover().
  virtual bool recoverable() const = 0;
  /// Configures and activates again at the present pose; clears the fault on success.
  virtual bool Recover() = 0;
  /// Clears a latched hardware fault (a reboot of the servos that report it), then Recover().
  virtual bool RebootFaultedServos() = 0;

  virtual const std::string& name() const = 0;
  virtual ArmRole role() const = 0;
  /// Its units: LCM values <-> joint angles, and the hardware spec (gripper rest, safe pose).
  virtual const ArmCodec& codec() const = 0;
  virtual const ArmState& state() const = 0;
  bool faulted() const { return !fault().empty(); }
  /// The fault is latched in the hardware (Recover() cannot clear it).
  virtual bool hardware_fault() const = 0;
  /// Why the arm is faulted, in words; empty when it is not.
  virtual const std::string& fault() const = 0;
  virtual const std::string& last_error() const = 0;
  /// Torque on: the arm holds or follows its goal.
  virtual bool active() const = 0;
  /// Findings of Configure() that do not stop the arm.
  virtual const std::vector<std::string>& warnings() const = 0;
  /// The transport's counters (all zero for an arm without a bus).
  virtual const dxl::BusCounters& bus_counters() const = 0;
};

}  // namespace msact::arm_bridge
