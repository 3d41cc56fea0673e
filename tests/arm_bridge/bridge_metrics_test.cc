#include "services/arm_bridge/bridge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/arm_bridge/bridge_fixture.h"

namespace msact::arm_bridge {
namespace {

using aloha::ArmJoint;
using aloha::Side;

// 100 ms (five 50 Hz states) of the last command; it took 221-243 ms (the state was published
// before the watchdog was evaluated, and the heartbeat waited for the 1 Hz metrics).
TEST_F(BridgeTest, TheDefaultWatchdogReportsHoldingWithinFiveTicksOfTheLastCommand) {
  Start();
  JointVector target = Pose();
  target[kLeftWaist] += 0.1;
  RunTicks(20, [&](int) { Send(Command(target)); });
  ASSERT_EQ(+states_.back().status, +arm_state_t::STATUS_OK);
  const size_t last_commanded = states_.size();
  RunTicks(5);
  size_t first_holding = states_.size();
  for (size_t i = last_commanded; i < states_.size(); ++i) {
    if (states_[i].status == arm_state_t::STATUS_HOLDING) {
      first_holding = i;
      break;
    }
  }
  ASSERT_LT(first_holding, states_.size()) << "no HOLDING state within 5 ticks (100 ms)";
  EXPECT_GE(first_holding - last_commanded, 2u) << "two missed commands are not yet a hold";
  EXPECT_TRUE(dut_->holding());
  const service_heartbeat_t beat = Heartbeat();  // no UpdateMetrics: the hold itself updates it
  EXPECT_EQ(+beat.state, +service_heartbeat_t::STATE_DEGRADED) << beat.state_detail;
  EXPECT_EQ(MetricOf(beat, "holding"), 1);
}

// #15.13: NaN never reaches the command filter over LCM (the node's validation drops it), so
// the heartbeat's non-finite counter stayed 0 whatever arrived; it now counts those drops.
TEST_F(BridgeTest, MalformedCommandsAreCountedInTheHeartbeat) {
  Start();
  JointVector target = Pose();
  target[kLeftWaist] = std::numeric_limits<double>::quiet_NaN();
  RunTicks(3, [&](int) { Send(Command(target)); });
  dut_->UpdateMetrics();
  EXPECT_EQ(MetricOf(Heartbeat(), "rejected_malformed"), 3);
  EXPECT_EQ(dut_->gate().filter().accepted(), 0);
}

}  // namespace
}  // namespace msact::arm_bridge
