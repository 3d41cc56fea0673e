#include "services/arm_bridge/benchmark.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <thread>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "services/arm_bridge/arm_rig.h"
#include "services/arm_bridge/bridge.h"
#include "services/common/clock.h"
#include "services/common/rate_loop.h"

namespace msact::arm_bridge {
namespace {

constexpr std::array<aloha::Side, 2> kSides = {aloha::Side::kLeft, aloha::Side::kRight};

struct Summary {
  double p50 = 0, p99 = 0, mean = 0, max = 0;
};

Summary Summarise(const std::vector<float>& values) {
  Summary s;
  if (values.empty()) return s;
  s.p50 = Percentile(values, 50);
  s.p99 = Percentile(values, 99);
  double sum = 0;
  for (float v : values) {
    sum += v;
    s.max = std::max<double>(s.max, v);
  }
  s.mean = sum / values.size();
  return s;
}

int64_t NowNs() { return DefaultClock().MonotonicNs(); }

// Bytes on the wire of one arm's goal sync write, and of a whole tick of it (the sync read
// request, every servo's status packet, the goal write).
size_t GoalWriteBytes(const DynamixelArm& arm) {
  std::vector<std::pair<uint8_t, std::vector<uint8_t>>> goals;
  for (int j = 0; j < aloha::kJointsPerArm; ++j) {
    goals.emplace_back(arm.servo_ids()[j], std::vector<uint8_t>(4, 0));
  }
  return dxl::SyncWritePacket(dxl::address::kGoalPosition, 4, goals).size();
}

size_t TickBytes(const DynamixelArm& arm) {
  size_t bytes =
      dxl::SyncReadPacket(dxl::kStateBlockAddress, dxl::kStateBlockSize, arm.servo_ids()).size();
  for (uint8_t id : arm.servo_ids()) {
    bytes += dxl::EncodeStatus(id, 0, std::vector<uint8_t>(dxl::kStateBlockSize, 0)).size();
  }
  return bytes + GoalWriteBytes(arm);
}

void BenchBusCycle(const BenchConfig& config, const ArmBridgeConfig& arm_config,
                   const RobotConfig& robot) {
  dxl::EmulatedBusOptions options;
  options.wire_timing = config.wire_timing;
  EmulatedRig emulated(arm_config, robot, false, options);
  ArmRig rig(&arm_config, &robot, emulated.paths(), ArmRig::Options{});
  std::array<DynamixelArm*, 2> arms = {rig.arm(ArmRole::kFollower, aloha::Side::kLeft),
                                       rig.arm(ArmRole::kFollower, aloha::Side::kRight)};
  for (DynamixelArm* arm : arms) {
    if (!arm->Configure() || !arm->Activate()) {
      std::printf("bus benchmark: %s\n", arm->last_error().c_str());
      return;
    }
    arm->Read();
  }
  const double us_per_byte = 10.0 * 1e6 / arm_config.baud_rate;
  const double wire_us = TickBytes(*arms[0]) * us_per_byte;
  const double write_us = GoalWriteBytes(*arms[0]) * us_per_byte;
  for (int parallel = 1; parallel <= 2; ++parallel) {
    std::vector<float> cycle_us;
    int failures = 0;
    for (int i = 0; i < config.bus_cycles; ++i) {
      std::array<double, 7> goal = arms[0]->state().joint_rad;
      goal[0] += 0.05 * std::sin(i * 0.05);
      goal[6] = 0.5;
      const int64_t t0 = NowNs();
      for (int a = 0; a < parallel; ++a) arms[a]->StartRead();
      for (int a = 0; a < parallel; ++a) failures += arms[a]->FinishRead() ? 0 : 1;
      for (int a = 0; a < parallel; ++a) arms[a]->Write(goal);
      cycle_us.push_back(static_cast<float>((NowNs() - t0) / 1000.0));
    }
    const Summary s = Summarise(cycle_us);
    std::printf(
        "bus cycle, %s (sync read of %zu servos + sync write of 7), %d cycles:\n"
        "  p50 %.0f us  p99 %.0f us  mean %.0f us  max %.0f us\n"
        "  (wire time per arm at %d bit/s: %.0f us, of which %.0f us are the goal write "
        "that is not waited for; %d failed reads)\n",
        parallel == 1 ? "one arm" : "two arms on two buses in parallel",
        arms[0]->servo_ids().size(), config.bus_cycles, s.p50, s.p99, s.mean, s.max,
        arm_config.baud_rate, wire_us, write_us, failures);
  }
}

// A stand-in for the policy: answers every ALOHA_STATE at once with an ALOHA_COMMAND.
class PolicyStandIn {
 public:
  explicit PolicyStandIn(const std::string& url, const RobotConfig& robot)
      : lcm_(url), robot_(robot) {}
  bool good() { return lcm_.good(); }
  void Run(const std::atomic<bool>* stop) {
    lcm_.subscribe(kStateChannel, &PolicyStandIn::OnState, this);
    while (!stop->load()) lcm_.handleTimeout(20);
  }
  int64_t sent() const { return seq_; }

 private:
  void OnState(const lcm::ReceiveBuffer*, const std::string&, const arm_state_t* state) {
    if (state->status == arm_state_t::STATUS_FAULT) return;
    arm_command_t command;
    command.seq = seq_++;
    command.source = "policy";
    command.observation_utime = state->utime;
    command.observation_seq = state->seq;
    command.num_joints = aloha::kNumJoints;
    command.position.assign(robot_.start_pose.begin(), robot_.start_pose.end());
    command.position[0] += 0.2 * std::sin(0.02 * command.seq);
    // Grippers stay at rest (closed), where the start-up ceremony left them: the figures are
    // those of a loop in step, not of the limiter slowing a first jump.
    for (aloha::Side side : kSides)
      command.position[aloha::JointIndex(side, aloha::ArmJoint::kGripper)] = 0.0;
    command.auth_size = 0;
    command.utime = std::chrono::duration_cast<std::chrono::microseconds>(
                        std::chrono::system_clock::now().time_since_epoch())
                        .count();
    lcm_.publish(kCommandChannel, &command);
  }
  lcm::LCM lcm_;
  const RobotConfig& robot_;
  int64_t seq_ = 0;
};

void BenchControlLoop(const BenchConfig& config, const ArmBridgeConfig& arm_config,
                      const RobotConfig& robot) {
  const std::string url =
      "udpm://239.255.76.67:" + std::to_string(20000 + getpid() % 20000) + "?ttl=0";
  dxl::EmulatedBusOptions options;
  options.wire_timing = config.wire_timing;
  EmulatedRig emulated(arm_config, robot, false, options);
  ArmRig rig(&arm_config, &robot, emulated.paths(), ArmRig::Options{});
  std::unique_ptr<LcmNode> node;
  try {
    node = std::make_unique<LcmNode>(url, "msact-arm-bridge-bench");
  } catch (const LcmError& error) {
    std::printf("control loop benchmark skipped: %s\n", error.what());
    return;
  }
  PolicyStandIn policy(url, robot);
  if (!policy.good()) {
    std::printf("control loop benchmark skipped: LCM failed on %s\n", url.c_str());
    return;
  }
  BridgeOptions bridge_options;
  bridge_options.ceremony_speed_rad_s = 2.0;  // to the start pose, where the policy commands
  ArmBridge bridge(bridge_options, &robot,
                   {rig.arm(ArmRole::kFollower, aloha::Side::kLeft),
                    rig.arm(ArmRole::kFollower, aloha::Side::kRight)},
                   {nullptr, nullptr}, node.get());
  bridge.Start();
  std::atomic<bool> stop{false};
  std::thread policy_thread([&] { policy.Run(&stop); });
  const int64_t end_ns = NowNs() + static_cast<int64_t>(config.loop_seconds * 1e9);
  bridge.Run([&] { return NowNs() >= end_ns; });
  stop = true;
  policy_thread.join();
  bridge.Stop();
  const BridgeStats s = bridge.stats();
  std::printf(
      "50 Hz follower loop, %.0f s, two emulated arms, policy stand-in over udpm:\n"
      "  period error  p50 %.0f us  p99 %.0f us  (%lld ticks)\n"
      "  tick work (read 2 arms, publish, write)  p50 %.0f us  p99 %.0f us\n"
      "  command -> goal write: from LCM receive  p50 %.0f us  p99 %.0f us;"
      " from command utime  p50 %.0f us  p99 %.0f us\n"
      "  commands sent %lld, accepted %lld, rejected %lld, goal writes %lld\n",
      config.loop_seconds, s.period_error_p50_us, s.period_error_p99_us,
      static_cast<long long>(s.ticks), s.bus_cycle_p50_us, s.bus_cycle_p99_us,
      s.command_latency_p50_us, s.command_latency_p99_us, s.command_age_p50_us,
      s.command_age_p99_us, static_cast<long long>(policy.sent()),
      static_cast<long long>(bridge.gate().filter().accepted()),
      static_cast<long long>(bridge.gate().filter().rejected_total()),
      static_cast<long long>(s.goal_writes));
}

}  // namespace

int RunBenchmark(const BenchConfig& config) {
  const RobotConfig robot = LoadRobotConfig(config.common);
  const ArmBridgeConfig arm_config = config.arm_config.empty()
                                         ? ArmBridgeConfig::Aloha()
                                         : ArmBridgeConfig::LoadFile(config.arm_config);
  std::printf(
      "msact-arm-bridge bench: emulated X-series chains on pseudo-terminals, wire timing "
      "%s, %u CPUs\n",
      config.wire_timing ? "on" : "off", std::thread::hardware_concurrency());
  BenchBusCycle(config, arm_config, robot);
  BenchControlLoop(config, arm_config, robot);
  return 0;
}

}  // namespace msact::arm_bridge
