#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "services/arm_bridge/arm_config.h"
#include "services/arm_bridge/dynamixel_arm.h"
#include "services/arm_bridge/dynamixel_bus.h"
#include "services/arm_bridge/emulated_bus.h"
#include "services/arm_bridge/emulated_servo_chain.h"
#include "services/arm_bridge/serial_port.h"

namespace msact::arm_bridge {

/// The arms a bridge drives: for each role and side a serial port, its bus and the arm on it.
/// Owns all of them; arm() pointers stay valid for the rig's lifetime. Not thread-safe.
class ArmRig {
 public:
  struct Options {
    dxl::SerialOptions serial;
    dxl::BusOptions bus;
    ArmOptions arm;
  };

  /// Opens the ports `paths[role][side]` (empty path: that arm is absent).
  /// The configs are borrowed and must outlive the rig. @throws dxl::SerialError.
  ArmRig(const ArmBridgeConfig* config, const RobotConfig* robot,
         const std::array<std::array<std::string, aloha::kNumArms>, 2>& paths,
         const Options& options);

  /// nullptr when that arm is absent.
  DynamixelArm* arm(ArmRole role, aloha::Side side);
  dxl::DynamixelBus* bus(ArmRole role, aloha::Side side);
  /// Every port's set-up warnings (latency timer, line rate).
  std::vector<std::string> warnings() const;

 private:
  struct Slot {
    std::unique_ptr<dxl::SerialPort> port;
    std::unique_ptr<dxl::DynamixelBus> bus;
    std::unique_ptr<DynamixelArm> arm;
  };
  static int Index(ArmRole role, aloha::Side side) {
    return static_cast<int>(role) * aloha::kNumArms + static_cast<int>(side);
  }
  std::array<Slot, 4> slots_;
};

/// Servo specs of one emulated arm: the IDs, shadows (Secondary ID = primary) and models of
/// `spec`, starting at `initial_pose` [rad; gripper normalised command units].
std::vector<dxl::EmulatedServoSpec> EmulatedArmServos(ArmRole role, const ArmHardwareSpec& spec,
                                                      const RobotConfig& robot,
                                                      const std::array<double, 7>& initial_pose,
                                                      int baud_rate);

/// Emulated arms behind pseudo-terminals, one chain and one server thread per arm (see
/// EmulatedBusServer): what `--bus emulated` runs, and what tests and the benchmark drive.
/// Arms start at their safe pose. Owns the chains and servers.
class EmulatedRig {
 public:
  /// `with_leaders`: also the two leader arms. `link_dir` (optional): a symlink per arm in this
  /// directory, named like the configured port (e.g. DIR/ttyDXL_puppet_left).
  /// @throws dxl::SerialError.
  EmulatedRig(const ArmBridgeConfig& config, const RobotConfig& robot, bool with_leaders,
              const dxl::EmulatedBusOptions& options = {}, const std::string& link_dir = "");
  /// nullptr for an arm that is not emulated.
  dxl::EmulatedServoChain* chain(ArmRole role, aloha::Side side);
  /// EmulatedBusServer::UnplugAdapter of an emulated arm's bus.
  void UnplugAdapter(ArmRole role, aloha::Side side);
  /// The device paths for ArmRig ("" for arms not emulated).
  std::array<std::array<std::string, aloha::kNumArms>, 2> paths() const;

 private:
  std::array<std::unique_ptr<dxl::EmulatedServoChain>, 4> chains_;
  std::array<std::unique_ptr<dxl::EmulatedBusServer>, 4> servers_;
};

}  // namespace msact::arm_bridge
