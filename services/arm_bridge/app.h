#pragma once

#include <array>
#include <string>
#include <vector>

#include "services/arm_bridge/arm_rig.h"
#include "services/arm_bridge/bridge.h"
#include "services/common/service_options.h"

namespace msact::arm_bridge {

/// Where the bridge's arms are.
enum class BusKind {
  kSerial,    ///< U2D2 adapters at the configured device paths
  kEmulated,  ///< emulated servo chains behind pseudo-terminals, in this process
  kMirror,    ///< no servos: MirrorArm copies the goals into the state with a lag
};
/// "serial", "emulated", "mirror". @throws ConfigError for anything else.
BusKind ParseBusKind(const std::string& text);

/// Everything `msact-arm-bridge run` needs, filled from flags by main.
struct RunConfig {
  CommonOptions common;
  std::string arm_config;  ///< config/arm_bridge/*.json; empty: ArmBridgeConfig::Aloha()
  BusKind bus = BusKind::kSerial;
  std::string port_dir;  ///< replace the directory of every configured port with this
  BridgeOptions bridge;
  ArmRig::Options rig;
  bool emulated_wire_timing = true;
  bool emulated_leader_motion = false;  ///< emulated teleop: leaders wave slowly "by hand"
};

/// Runs the bridge until SIGINT/SIGTERM: start-up ceremony, 50 Hz loop, shut-down ceremony.
/// Returns the exit code. @throws ConfigError, BridgeError, dxl::SerialError, LcmError.
int RunBridge(const RunConfig& config);

struct EmulateConfig {
  CommonOptions common;
  std::string arm_config;
  std::string link_dir;  ///< symlinks named like the configured ports are created here
  bool leaders = true;
  bool wire_timing = true;
};
/// Serves emulated arms on pseudo-terminals until SIGINT/SIGTERM, so that another process can
/// run `msact-arm-bridge run --port-dir DIR` against them exactly as against hardware.
int RunEmulator(const EmulateConfig& config);

struct ScanConfig {
  std::string port;
  int baud_rate = 1'000'000;
};
/// Bring-up tool: checks the adapter (latency timer), pings every ID, prints what answers.
int RunScan(const ScanConfig& config);

/// Writes a fresh random command key in hex to `path` (mode 0600). Refuses to overwrite unless
/// `force`.
int RunKeygen(const std::string& path, bool force);

/// The directory of every configured port replaced by `dir` (e.g. /dev/ttyDXL_puppet_left ->
/// DIR/ttyDXL_puppet_left).
std::array<std::array<std::string, aloha::kNumArms>, 2> PortsIn(const ArmBridgeConfig& config,
                                                                const std::string& dir);

}  // namespace msact::arm_bridge
