#include "services/arm_bridge/app.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

#include "services/arm_bridge/mirror_arm.h"
#include "services/arm_control/command_auth.h"
#include "services/common/lcm_node.h"
#include "services/common/shutdown.h"

namespace msact::arm_bridge {
namespace {

constexpr std::array<aloha::Side, 2> kSides = {aloha::Side::kLeft, aloha::Side::kRight};

ArmBridgeConfig LoadArmConfig(const std::string& path) {
  return path.empty() ? ArmBridgeConfig::Aloha() : ArmBridgeConfig::LoadFile(path);
}

// Emulated teleop without a person: the leaders' hands trace a slow figure.
void WaveLeaders(EmulatedRig* rig, const ArmBridgeConfig& config, const RobotConfig& robot,
                 double t_s) {
  for (aloha::Side side : kSides) {
    dxl::EmulatedServoChain* chain = rig->chain(ArmRole::kLeader, side);
    if (chain == nullptr) continue;
    const ArmHardwareSpec& spec = config.leader;
    const ArmCodec codec(ArmRole::kLeader, &spec, &robot);
    const double phase = 2.0 * M_PI * t_s / 6.0 + (side == aloha::Side::kRight ? M_PI : 0.0);
    std::array<double, 7> pose{};
    for (int j = 0; j < aloha::kJointsPerArm; ++j) {
      pose[j] = robot.start_pose[aloha::JointIndex(side, static_cast<aloha::ArmJoint>(j))];
    }
    pose[0] += 0.4 * std::sin(phase);
    pose[1] += 0.2 * std::sin(2 * phase);
    pose[6] = 0.5 + 0.5 * std::sin(phase);
    for (int j = 0; j < aloha::kJointsPerArm; ++j) {
      const int32_t ticks = codec.TicksFromJoint(j, codec.JointFromCommand(j, pose[j]));
      chain->MoveByHand(spec.joints[j].id, ticks);
      if (spec.joints[j].shadow_id) chain->MoveByHand(*spec.joints[j].shadow_id, ticks);
    }
  }
}

}  // namespace

std::array<std::array<std::string, aloha::kNumArms>, 2> PortsIn(const ArmBridgeConfig& config,
                                                                const std::string& dir) {
  std::array<std::array<std::string, aloha::kNumArms>, 2> paths;
  for (ArmRole role : {ArmRole::kFollower, ArmRole::kLeader}) {
    for (aloha::Side side : kSides) {
      const std::string& port = config.port(role, side);
      paths[static_cast<int>(role)][static_cast<int>(side)] =
          dir.empty() ? port : dir + "/" + port.substr(port.find_last_of('/') + 1);
    }
  }
  return paths;
}

BusKind ParseBusKind(const std::string& text) {
  if (text == "serial") return BusKind::kSerial;
  if (text == "emulated") return BusKind::kEmulated;
  if (text == "mirror") return BusKind::kMirror;
  throw ConfigError("--bus: '" + text + "' (serial, emulated or mirror)");
}

int RunBridge(const RunConfig& config) {
  const RobotConfig robot = LoadRobotConfig(config.common);
  const ArmBridgeConfig arm_config = LoadArmConfig(config.arm_config);
  BridgeOptions options = config.bridge;
  const std::string url = ResolveLcmUrl(config.common.lcm_url);
  if (!options.gate.filter.key && url.rfind("udpm", 0) == 0 &&
      url.find("ttl=0") == std::string::npos && options.mode == BridgeMode::kFollower) {
    spdlog::warn(
        "LCM reaches other hosts ({}) and commands are not authenticated: anyone on the "
        "network can move the arms. Use --auth-key-file.",
        url);
  }
  const bool with_leaders = options.mode == BridgeMode::kTeleop;

  // [role][side]; leaders only in teleop.
  std::array<std::array<ArmInterface*, aloha::kNumArms>, 2> arms{};
  std::unique_ptr<MirrorRig> mirrors;
  std::unique_ptr<EmulatedRig> emulated;
  std::unique_ptr<ArmRig> rig;
  std::array<std::array<std::string, aloha::kNumArms>, 2> paths;
  if (config.bus == BusKind::kMirror) {
    mirrors = std::make_unique<MirrorRig>(&arm_config, &robot, with_leaders, &DefaultClock());
    for (ArmRole role : {ArmRole::kFollower, ArmRole::kLeader}) {
      for (aloha::Side side : kSides) {
        arms[static_cast<int>(role)][static_cast<int>(side)] = mirrors->arm(role, side);
      }
    }
    spdlog::info("mirror arms: no servos, the goals become the state with a 30 ms lag");
  } else if (config.bus == BusKind::kEmulated) {
    dxl::EmulatedBusOptions emulated_options;
    emulated_options.wire_timing = config.emulated_wire_timing;
    emulated = std::make_unique<EmulatedRig>(arm_config, robot, with_leaders, emulated_options);
    paths = emulated->paths();
    spdlog::info("emulated servo chains on {}, {}", paths[0][0], paths[0][1]);
  } else {
    paths = PortsIn(arm_config, config.port_dir);
  }
  if (!with_leaders) paths[static_cast<int>(ArmRole::kLeader)] = {"", ""};
  if (config.bus != BusKind::kMirror) {
    ArmRig::Options rig_options = config.rig;
    if (emulated) {
      // The emulated servos are threads of this process and may wait for a CPU on a loaded
      // machine, which real servos never do: give them more time before a reply counts as lost.
      rig_options.bus.timeout_margin_us =
          std::max<int64_t>(rig_options.bus.timeout_margin_us, 10'000);
    }
    rig = std::make_unique<ArmRig>(&arm_config, &robot, paths, rig_options);
    for (const std::string& warning : rig->warnings()) spdlog::warn("{}", warning);
    for (ArmRole role : {ArmRole::kFollower, ArmRole::kLeader}) {
      for (aloha::Side side : kSides) {
        arms[static_cast<int>(role)][static_cast<int>(side)] = rig->arm(role, side);
      }
    }
  }

  LcmNode node(url, "msact-arm-bridge");
  InstallShutdownHandlers();
  ArmBridge bridge(options, &robot, arms[static_cast<int>(ArmRole::kFollower)],
                   arms[static_cast<int>(ArmRole::kLeader)], &node);
  bridge.Start(ShutdownRequested);
  const auto start = std::chrono::steady_clock::now();
  bridge.Run([&] {
    if (ShutdownRequested()) return true;
    if (emulated && config.emulated_leader_motion) {
      const double t =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      WaveLeaders(emulated.get(), arm_config, robot, t);
    }
    return false;
  });
  spdlog::info("stopping");
  bridge.Stop();
  const BridgeStats stats = bridge.stats();
  spdlog::info(
      "{} ticks, {} goal writes, {} commands accepted, {} rejected; period error p99 "
      "{:.0f} us",
      stats.ticks, stats.goal_writes, bridge.gate().filter().accepted(),
      bridge.gate().filter().rejected_total(), stats.period_error_p99_us);
  return 0;
}

int RunEmulator(const EmulateConfig& config) {
  const RobotConfig robot = LoadRobotConfig(config.common);
  const ArmBridgeConfig arm_config = LoadArmConfig(config.arm_config);
  dxl::EmulatedBusOptions options;
  options.wire_timing = config.wire_timing;
  EmulatedRig rig(arm_config, robot, config.leaders, options, config.link_dir);
  const auto paths = rig.paths();
  for (const auto& role : paths) {
    for (const std::string& path : role) {
      if (!path.empty()) std::printf("%s\n", path.c_str());
    }
  }
  std::fflush(stdout);
  InstallShutdownHandlers();
  while (!ShutdownRequested()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return 0;
}

int RunScan(const ScanConfig& config) {
  dxl::SerialOptions serial;
  serial.baud_rate = config.baud_rate;
  dxl::SerialPort port(config.port, serial);
  for (const std::string& warning : port.warnings()) std::printf("warning: %s\n", warning.c_str());
  const std::optional<int> latency = dxl::ReadLatencyTimerMs(config.port, serial.sysfs_root);
  std::printf(
      "%s at %d bit/s, USB latency timer: %s\n", config.port.c_str(), port.baud_rate(),
      latency ? (std::to_string(*latency) + " ms").c_str() : "n/a (not a USB-serial device)");
  dxl::DynamixelBus bus(&port, dxl::BusOptions{});
  const std::vector<dxl::PingInfo> found = bus.Scan();
  if (found.empty()) {
    std::printf("no servo answered (check power, the baud rate and Protocol 2.0)\n");
    return 1;
  }
  std::printf("%-4s %-12s %-4s %-24s %-7s %-9s %-9s %s\n", "ID", "model", "fw", "mode", "torque",
              "position", "shadow", "hardware error");
  for (const dxl::PingInfo& info : found) {
    const auto model = dxl::FindServoModel(info.model_number);
    const dxl::Reply mode = bus.Read(info.id, dxl::address::kOperatingMode, 2);
    const dxl::Reply torque = bus.Read(info.id, dxl::address::kTorqueEnable, 1);
    const dxl::Reply error = bus.Read(info.id, dxl::address::kHardwareErrorStatus, 1);
    const dxl::Reply position = bus.Read(info.id, dxl::address::kPresentPosition, 4);
    std::printf(
        "%-4d %-12s %-4d %-24s %-7s %-9s %-9s %s\n", info.id,
        model ? model->name.c_str() : std::to_string(info.model_number).c_str(),
        info.firmware_version,
        mode.accepted()
            ? dxl::OperatingModeName(static_cast<dxl::OperatingMode>(mode.data[0])).c_str()
            : "?",
        torque.accepted() ? (torque.data[0] ? "on" : "off") : "?",
        position.accepted() ? std::to_string(dxl::ReadLeSigned(position.data.data(), 4)).c_str()
                            : "?",
        mode.accepted() && mode.data[1] <= dxl::kMaxServoId ? std::to_string(mode.data[1]).c_str()
                                                            : "-",
        error.accepted() ? dxl::DescribeHardwareError(error.data[0]).c_str() : "?");
  }
  return 0;
}

int RunKeygen(const std::string& path, bool force) {
  const int fd =
      open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (force ? O_TRUNC : O_EXCL), 0600);
  if (fd < 0) {
    spdlog::error("cannot create {}: {}{}", path, std::strerror(errno),
                  errno == EEXIST ? " (--force overwrites)" : "");
    return 1;
  }
  const std::string hex = arm_control::CommandKey::Generate().ToHex() + "\n";
  const bool ok = write(fd, hex.data(), hex.size()) == static_cast<ssize_t>(hex.size());
  fchmod(fd, 0600);
  close(fd);
  if (!ok) return 1;
  std::printf(
      "wrote a %zu-byte command key to %s; give the same file to the commanding "
      "service and to msact-arm-bridge --auth-key-file\n",
      arm_control::CommandKey::kGeneratedBytes, path.c_str());
  return 0;
}

}  // namespace msact::arm_bridge
