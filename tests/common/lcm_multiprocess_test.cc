// Two real processes over UDP multicast on loopback (udpm with ttl=0): the subscriber receives
// the messages, the publisher's heartbeats arrive, and seq gaps are counted.
#include <gtest/gtest.h>
#include <signal.h>

#include <string>
#include <vector>

#include "services/common/lcm_node.h"
#include "tests/common/test_support.h"

namespace msact {
namespace {

using testing::SpawnProcess;
using testing::WaitProcess;

TEST(LcmMultiprocessTest, MessagesHeartbeatsAndSeqGapsCrossProcesses) {
  const std::string url = testing::UniqueUdpmUrl(20000, 20000);
  LcmNode dut(url, "msact-multiprocess-test");
  std::vector<arm_state_t> states;
  std::vector<service_heartbeat_t> beats;
  dut.Subscribe<arm_state_t>(
      "ALOHA_STATE", [&](const arm_state_t& m, const ReceiveInfo&) { states.push_back(m); });
  dut.Subscribe<service_heartbeat_t>("SERVICE_HEARTBEAT",
                                     [&](const service_heartbeat_t& m, const ReceiveInfo&) {
                                       if (m.service == "msact-lcm-test-peer") beats.push_back(m);
                                     });
  constexpr int kCount = 60;
  constexpr int kSkipEvery = 10;  // seq numbers 10, 21, 32, 43, 54 are never sent: 5 gaps
  const pid_t peer =
      SpawnProcess({MSACT_LCM_TEST_PEER, "--url", url, "--count", std::to_string(kCount),
                    "--skip-every", std::to_string(kSkipEvery), "--period-ms", "20"});
  ASSERT_GT(peer, 0);
  // 60 messages at 20 ms take 1.2 s; wait up to 10 s for them and two heartbeats.
  const int64_t deadline = dut.clock().MonotonicNs() + 10'000'000'000LL;
  while (dut.clock().MonotonicNs() < deadline &&
         (states.size() < static_cast<size_t>(kCount) || beats.size() < 2)) {
    dut.HandleFor(50);
  }
  kill(peer, SIGTERM);
  EXPECT_EQ(WaitProcess(peer), 0) << "peer did not shut down cleanly";

  ASSERT_EQ(states.size(), static_cast<size_t>(kCount));
  EXPECT_DOUBLE_EQ(states.back().position[0], 0.001 * (kCount - 1));
  EXPECT_EQ(dut.counters("ALOHA_STATE").dropped, kCount / kSkipEvery - 1);
  EXPECT_EQ(dut.counters("ALOHA_STATE").invalid, 0);
  ASSERT_GE(beats.size(), 2u);
  // lcm-gen constants have no out-of-line definition: compare by value.
  EXPECT_EQ(+beats.back().state, +service_heartbeat_t::STATE_RUNNING);
  EXPECT_EQ(beats.back().pid, peer);
  EXPECT_GT(beats.back().seq, beats.front().seq);
}

}  // namespace
}  // namespace msact
