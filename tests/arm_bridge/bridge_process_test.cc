// msact-arm-bridge as a real process on udpm: `run --bus emulated`, and `run` against a device
// path served by a separate `emulate` process (the code path a U2D2 takes). Commands go in,
// ALOHA_STATE and heartbeats come out, SIGTERM parks and exits cleanly.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "services/arm_bridge/bridge.h"
#include "services/common/lcm_node.h"

extern char** environ;

namespace msact::arm_bridge {
namespace {

// On a loaded test machine the emulator and the pty's kernel worker may wait for a CPU.
const char* const kPatientBus[] = {"--bus-timeout-margin", "50ms", "--bus-retries", "3"};

constexpr int kLeftWaist = aloha::JointIndex(aloha::Side::kLeft, aloha::ArmJoint::kWaist);

std::string UniqueUrl(int offset) {
  const int port = 40000 + static_cast<int>((getpid() * 2 + offset) % 20000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
}

pid_t Spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

// Waits up to `timeout_s` for the child; returns its exit status or -1.
int WaitExit(pid_t pid, double timeout_s) {
  for (int i = 0; i < timeout_s * 100; ++i) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    usleep(10'000);
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

class BridgeProcessTest : public ::testing::Test {
 protected:
  void Listen(const std::string& url) {
    node_ = std::make_unique<LcmNode>(url, "msact-arm-bridge-test");
    node_->Subscribe<arm_state_t>(
        kStateChannel, [this](const arm_state_t& m, const ReceiveInfo&) { states_.push_back(m); });
    node_->Subscribe<service_heartbeat_t>("SERVICE_HEARTBEAT",
                                          [this](const service_heartbeat_t& m, const ReceiveInfo&) {
                                            if (m.service == "msact-arm-bridge")
                                              beats_.push_back(m);
                                          });
  }
  // Handles LCM until `done` or the timeout; returns `done()`.
  bool WaitFor(const std::function<bool()>& done, double timeout_s,
               const std::function<void()>& each = nullptr) {
    const int64_t deadline = DefaultClock().MonotonicNs() + static_cast<int64_t>(timeout_s * 1e9);
    while (DefaultClock().MonotonicNs() < deadline) {
      if (done()) return true;
      node_->HandleFor(20);
      if (each) each();
    }
    return done();
  }
  void SendCommand(double left_waist) {
    arm_command_t msg;
    msg.utime = DefaultClock().NowUtime();
    msg.seq = seq_++;
    msg.source = "policy";
    msg.observation_utime = states_.empty() ? 0 : states_.back().utime;
    msg.observation_seq = states_.empty() ? 0 : states_.back().seq;
    msg.num_joints = aloha::kNumJoints;
    const RobotConfig robot = RobotConfig::OriginalAloha();
    msg.position.assign(robot.start_pose.begin(), robot.start_pose.end());
    msg.position[kLeftWaist] = left_waist;
    msg.auth_size = 0;
    node_->PublishAsIs(kCommandChannel, msg);
  }
  // States flow, a command stream moves the left waist, the heartbeat counts the commands.
  void ExpectTheBridgeFollows() {
    ASSERT_TRUE(WaitFor([&] { return states_.size() >= 5; }, 20.0)) << "no ALOHA_STATE";
    EXPECT_EQ(states_.back().num_joints, aloha::kNumJoints);
    const double target = 0.35;
    EXPECT_TRUE(
        WaitFor([&] { return std::abs(states_.back().position[kLeftWaist] - target) < 0.01; }, 10.0,
                [&] { SendCommand(target); }))
        << "left waist at " << states_.back().position[kLeftWaist];
    EXPECT_EQ(+states_.back().status, +arm_state_t::STATUS_OK) << states_.back().status_detail;
    const size_t beats = beats_.size();
    ASSERT_TRUE(WaitFor([&] { return beats_.size() > beats; }, 3.0, [&] { SendCommand(target); }));
    const service_heartbeat_t& beat = beats_.back();
    bool found = false;
    for (int i = 0; i < beat.num_metrics; ++i) {
      if (beat.metric_names[i] == "commands_accepted") {
        found = true;
        EXPECT_GT(beat.metric_values[i], 0);
      }
    }
    EXPECT_TRUE(found);
  }

  std::unique_ptr<LcmNode> node_;
  std::vector<arm_state_t> states_;
  std::vector<service_heartbeat_t> beats_;
  int64_t seq_ = 0;
};

TEST_F(BridgeProcessTest, EmulatedBusFollowsCommandsAndExitsCleanlyOnSigterm) {
  const std::string url = UniqueUrl(0);
  Listen(url);
  const pid_t bridge =
      Spawn({MSACT_ARM_BRIDGE, "--lcm-url", url, "run", "--bus", "emulated", "--ceremony-speed",
             "3", kPatientBus[0], kPatientBus[1], kPatientBus[2], kPatientBus[3]});
  ASSERT_GT(bridge, 0);
  ExpectTheBridgeFollows();
  kill(bridge, SIGTERM);
  EXPECT_EQ(WaitExit(bridge, 20.0), 0);
}

TEST_F(BridgeProcessTest, MirrorBusRunsTheBridgeWithoutServos) {
  const std::string url = UniqueUrl(3);
  Listen(url);
  const pid_t bridge = Spawn(
      {MSACT_ARM_BRIDGE, "--lcm-url", url, "run", "--bus", "mirror", "--ceremony-speed", "3"});
  ASSERT_GT(bridge, 0);
  ExpectTheBridgeFollows();
  kill(bridge, SIGTERM);
  EXPECT_EQ(WaitExit(bridge, 20.0), 0);
}

TEST_F(BridgeProcessTest, SerialBusAgainstAnEmulatorProcessThroughDevicePaths) {
  const std::string url = UniqueUrl(1);
  const std::string dir = testing::TempDir() + "/msact_ports_" + std::to_string(getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  Listen(url);
  const pid_t emulator = Spawn({MSACT_ARM_BRIDGE, "emulate", "--link-dir", dir, "--no-leaders"});
  ASSERT_GT(emulator, 0);
  const std::string left = dir + "/ttyDXL_puppet_left";
  for (int i = 0; i < 500 && access(left.c_str(), F_OK) != 0; ++i) usleep(10'000);
  ASSERT_EQ(access(left.c_str(), F_OK), 0) << "the emulator made no " << left;
  usleep(100'000);  // both links
  const pid_t bridge =
      Spawn({MSACT_ARM_BRIDGE, "--lcm-url", url, "run", "--bus", "serial", "--port-dir", dir,
             "--no-ceremonies", kPatientBus[0], kPatientBus[1], kPatientBus[2], kPatientBus[3]});
  ASSERT_GT(bridge, 0);
  ExpectTheBridgeFollows();
  kill(bridge, SIGTERM);
  EXPECT_EQ(WaitExit(bridge, 20.0), 0);
  kill(emulator, SIGTERM);
  EXPECT_EQ(WaitExit(emulator, 10.0), 0);
  std::system(("rm -rf " + dir).c_str());
}

TEST_F(BridgeProcessTest, AMissingAdapterFailsWithOneClearLine) {
  const pid_t bridge = Spawn(
      {MSACT_ARM_BRIDGE, "--lcm-url", "memq://", "run", "--port-dir", "/nonexistent_msact_dir"});
  ASSERT_GT(bridge, 0);
  EXPECT_EQ(WaitExit(bridge, 10.0), 1);
}

// #15.7: a malformed duration flag is a flag error (exit 2), not std::terminate; a bare number
// is one too, so that a watchdog cannot be set in the wrong unit.
TEST_F(BridgeProcessTest, AMalformedWatchdogFlagIsAFlagErrorNotAnAbort) {
  for (const char* value : {"abc", "12x", "-5ms", "60", "99999999999999999999s"}) {
    const pid_t bridge = Spawn({MSACT_ARM_BRIDGE, "--lcm-url", "memq://", "run", "--bus",
                                "emulated", "--watchdog", value});
    ASSERT_GT(bridge, 0);
    EXPECT_EQ(WaitExit(bridge, 10.0), 2) << value;
  }
}

}  // namespace
}  // namespace msact::arm_bridge
