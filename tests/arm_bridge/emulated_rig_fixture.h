#pragma once

#include <memory>

#include "services/arm_bridge/arm_rig.h"

namespace msact::arm_bridge {

/// Emulated ALOHA arms behind ptys and the ArmRig that opens them, as `--bus emulated` wires
/// them. Bus timeouts get a generous margin and retries: on a loaded test machine the emulator
/// threads — and the kernel worker that moves pty bytes from one side to the other — may wait
/// tens of milliseconds for a CPU, which a real servo never does.
struct EmulatedRigFixture {
  explicit EmulatedRigFixture(bool leaders, ArmOptions arm_options = {})
      : config(ArmBridgeConfig::Aloha()), robot(RobotConfig::OriginalAloha()) {
    emulated = std::make_unique<EmulatedRig>(config, robot, leaders);
    ArmRig::Options options;
    options.bus.timeout_margin_us = 50'000;
    options.bus.retries = 3;
    options.arm = arm_options;
    rig = std::make_unique<ArmRig>(&config, &robot, emulated->paths(), options);
  }
  DynamixelArm* arm(ArmRole role, aloha::Side side) { return rig->arm(role, side); }
  dxl::EmulatedServoChain* chain(ArmRole role, aloha::Side side) {
    return emulated->chain(role, side);
  }
  /// The emulator's reading of joint `j` of an arm, converted to radians.
  double EmulatedJoint(ArmRole role, aloha::Side side, int j) {
    const ArmHardwareSpec& spec = config.spec(role);
    const ArmCodec codec(role, &spec, &robot);
    return codec.JointFromTicks(j, *chain(role, side)->PresentPosition(spec.joints[j].id));
  }

  ArmBridgeConfig config;
  RobotConfig robot;
  std::unique_ptr<EmulatedRig> emulated;
  std::unique_ptr<ArmRig> rig;
};

}  // namespace msact::arm_bridge
