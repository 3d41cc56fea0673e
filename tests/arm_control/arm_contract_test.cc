// One arm contract: the same hostile ALOHA_COMMAND sequence, tick by tick, to msact-arm-bridge's
// loop (emulated Dynamixel arms) and to msact-sim's service (fast mode, no cameras), each with an
// in-process LCM and a fake clock that advances 20 ms per tick. Both must accept, reject (for the
// same reasons) and hold at the same ticks, and say so in the same heartbeat metrics.
#include <gtest/gtest.h>

#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "services/arm_bridge/bridge.h"
#include "services/arm_control/command_auth.h"
#include "services/common/channels.h"
#include "services/sim/sim_service.h"
#include "tests/arm_bridge/emulated_rig_fixture.h"

namespace msact {
namespace {

constexpr int64_t kTickNs = aloha::kControlPeriodUs * 1000;

// What the test sends in one tick: commands, each described by how it is built.
enum class Kind {
  kValid,
  kForeignSource,
  kStale,
  kFromFuture,
  kWrongLength,
  kNotANumber,
  kUnsigned,
  kForged,
  kReplay,              // repeats the seq of the last accepted command
  kRestartedPublisher,  // seq starts over after a second of silence
};

class Commander {
 public:
  explicit Commander(const arm_control::CommandKey& key) : key_(key) {}

  arm_command_t Make(Kind kind, int64_t now_utime, const JointVector& pose) {
    arm_command_t msg{};
    msg.utime = now_utime;
    msg.seq = ++seq_;
    msg.source = "policy";
    msg.num_joints = aloha::kNumJoints;
    msg.position.assign(pose.begin(), pose.end());
    msg.auth_size = 0;
    switch (kind) {
      case Kind::kValid:
        last_valid_seq_ = msg.seq;
        break;
      case Kind::kForeignSource:
        msg.source = "intruder";
        break;
      case Kind::kStale:
        msg.utime = now_utime - 300'000;
        break;
      case Kind::kFromFuture:
        msg.utime = now_utime + 100'000;
        break;
      case Kind::kWrongLength:
        msg.num_joints = 6;
        msg.position.resize(6);
        break;
      case Kind::kNotANumber:
        msg.position[3] = std::numeric_limits<double>::quiet_NaN();
        break;
      case Kind::kUnsigned:
        return msg;
      case Kind::kForged:
        arm_control::SignCommand(&msg, arm_control::CommandKey::Generate());
        return msg;
      case Kind::kReplay:
        msg.seq = last_valid_seq_;
        break;
      case Kind::kRestartedPublisher:
        seq_ = 0;
        msg.seq = 0;
        break;
    }
    arm_control::SignCommand(&msg, key_);
    return msg;
  }

 private:
  arm_control::CommandKey key_;
  int64_t seq_ = 0;
  int64_t last_valid_seq_ = 0;
};

// The script: tick -> commands sent right after that tick's ALOHA_STATE.
std::map<int, std::vector<Kind>> Script() {
  std::map<int, std::vector<Kind>> script = {
      {3, {Kind::kValid}},
      {4, {Kind::kValid, Kind::kForeignSource}},
      {5, {Kind::kStale, Kind::kValid}},
      {6, {Kind::kFromFuture, Kind::kWrongLength}},
      {7, {Kind::kNotANumber, Kind::kUnsigned, Kind::kForged}},
      {8, {Kind::kReplay, Kind::kValid}},
      // 9..13 silent: 100 ms, past the 60 ms watchdog
      {14, {Kind::kValid}},
      {15, {Kind::kValid}},
      // 16..70 silent: more than a second, so a seq starting over is a restarted publisher
      {71, {Kind::kRestartedPublisher}},
      {72, {Kind::kValid}},
  };
  return script;
}
constexpr int kTicks = 75;

// The decisions an arm side made by the end of a tick, as its ALOHA_STATE and heartbeat say.
std::string Decisions(const arm_state_t& state, const service_heartbeat_t& beat) {
  std::ostringstream out;
  out << (state.status == arm_state_t::STATUS_HOLDING ? "HOLDING" : "OK");
  for (int i = 0; i < beat.num_metrics; ++i) {
    const std::string& name = beat.metric_names[i];
    const bool contract = (name.rfind("rejected_", 0) == 0 && name != "rejected_not_ready") ||
                          name == "commands_accepted" || name == "holding" ||
                          name == "watchdog_holds" || name == "publisher_restarts";
    if (contract) out << ' ' << name << '=' << beat.metric_values[i];
  }
  return out.str();
}

arm_control::CommandGateOptions ContractOptions(const arm_control::CommandKey& key) {
  arm_control::CommandGateOptions options;
  options.filter.allowed_sources = {"policy"};
  options.filter.key = key;
  // The bridge's arms stand where the emulator powers them up, the sim's at the start pose: the
  // start-up guard (tested on each side) would ramp one and not the other.
  options.startup.tolerance_rad = 10.0;
  return options;
}

std::vector<std::string> RunBridge(const arm_control::CommandKey& key) {
  arm_bridge::EmulatedRigFixture rig(false);
  FakeClock clock;
  LcmNode node("memq://", "msact-arm-bridge");
  std::optional<arm_state_t> state;
  node.Subscribe<arm_state_t>(kStateChannel,
                              [&](const arm_state_t& m, const ReceiveInfo&) { state = m; });
  arm_bridge::BridgeOptions options;
  options.ceremonies = false;
  options.gate = ContractOptions(key);
  arm_bridge::ArmBridge bridge(options, &rig.robot,
                               {rig.arm(arm_bridge::ArmRole::kFollower, aloha::Side::kLeft),
                                rig.arm(arm_bridge::ArmRole::kFollower, aloha::Side::kRight)},
                               {nullptr, nullptr}, &node, &clock);
  bridge.Start();
  Commander commander(key);
  const auto script = Script();
  std::vector<std::string> decisions;
  for (int tick = 0; tick < kTicks; ++tick) {
    bridge.Tick();
    bridge.HandleMessages();  // its own ALOHA_STATE
    if (const auto it = script.find(tick); it != script.end()) {
      for (Kind kind : it->second) {
        node.PublishAsIs(kCommandChannel,
                         commander.Make(kind, clock.NowUtime(), rig.robot.start_pose));
      }
    }
    bridge.HandleMessages();
    bridge.UpdateMetrics();
    decisions.push_back(state ? Decisions(*state, node.MakeHeartbeat()) : "no state");
    clock.AdvanceNs(kTickNs);
  }
  return decisions;
}

std::vector<std::string> RunSim(const arm_control::CommandKey& key) {
  FakeClock clock;
  LcmNode node("memq://", "msact-sim");
  std::optional<arm_state_t> state;
  node.Subscribe<arm_state_t>(kStateChannel,
                              [&](const arm_state_t& m, const ReceiveInfo&) { state = m; });
  sim::SimServiceConfig config;
  config.cameras = {};
  config.mode = sim::StepMode::kFast;
  config.gate = ContractOptions(key);
  const RobotConfig robot = RobotConfig::OriginalAloha();
  sim::SimService sim(config, robot, &node, &clock);
  Commander commander(key);
  const auto script = Script();
  std::vector<std::string> decisions;
  for (int tick = 0; tick < kTicks; ++tick) {
    // Queued now, taken by the tick after it publishes its ALOHA_STATE and before it steps:
    // the moment the bridge takes them too.
    if (const auto it = script.find(tick); it != script.end()) {
      for (Kind kind : it->second) {
        node.PublishAsIs(kCommandChannel, commander.Make(kind, clock.NowUtime(), robot.start_pose));
      }
    }
    sim.RunTick();
    decisions.push_back(state ? Decisions(*state, node.MakeHeartbeat()) : "no state");
    clock.AdvanceNs(kTickNs);
  }
  return decisions;
}

TEST(ArmContractTest, BridgeAndSimMakeTheSameDecisionsOnTheSameHostileSequence) {
  const arm_control::CommandKey key = arm_control::CommandKey::Generate();
  const std::vector<std::string> bridge = RunBridge(key);
  const std::vector<std::string> sim = RunSim(key);
  ASSERT_EQ(bridge.size(), sim.size());
  for (size_t tick = 0; tick < bridge.size(); ++tick) {
    EXPECT_EQ(bridge[tick], sim[tick]) << "tick " << tick;
  }
  // And the decisions are the contract's, not merely equal.
  auto holding = [&](int tick) { return sim[tick].rfind("HOLDING", 0) == 0; };
  EXPECT_TRUE(holding(3)) << "waiting for the first valid command";
  EXPECT_FALSE(holding(4));
  EXPECT_FALSE(holding(11)) << "40 ms of silence is within the watchdog";
  EXPECT_TRUE(holding(12)) << "80 ms is not";
  EXPECT_FALSE(holding(15));
  const std::string& last = sim.back();
  for (const char* expected :
       {"commands_accepted=8", "rejected_wrong_source=1", "rejected_stale=1",
        "rejected_from_future=1", "rejected_wrong_length=1", "rejected_malformed=1",
        "rejected_unauthenticated=1", "rejected_bad_signature=1", "rejected_out_of_order=1",
        "publisher_restarts=1", "watchdog_holds=2"}) {
    EXPECT_NE(last.find(expected), std::string::npos) << expected << " in " << last;
  }
}

}  // namespace
}  // namespace msact
