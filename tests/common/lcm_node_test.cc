#include "services/common/lcm_node.h"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

namespace msact {
namespace {

// memq:// delivers in-process, so these tests need no network.
class LcmNodeTest : public ::testing::Test {
 protected:
  FakeClock clock_;
  LcmNode dut_{"memq://", "msact-test", &clock_};
  std::vector<arm_state_t> received_;

  void SetUp() override {
    dut_.Subscribe<arm_state_t>("ALOHA_STATE", [this](const arm_state_t& msg, const ReceiveInfo&) {
      received_.push_back(msg);
    });
  }

  static arm_state_t State(int64_t seq) {
    arm_state_t m;
    m.utime = 100 + seq;
    m.seq = seq;
    m.num_joints = 1;
    m.joint_names = {"j"};
    m.position = {0.1};
    m.velocity = {0};
    m.effort = {0};
    m.status = arm_state_t::STATUS_OK;
    return m;
  }
};

TEST_F(LcmNodeTest, DeliversValidMessagesUntouched) {
  arm_state_t sent = State(0);
  ASSERT_TRUE(dut_.PublishAsIs("ALOHA_STATE", sent));
  EXPECT_EQ(dut_.HandleFor(100), 1);
  ASSERT_EQ(received_.size(), 1u);
  EXPECT_EQ(received_[0].position, sent.position);
  EXPECT_EQ(received_[0].utime, sent.utime);
  EXPECT_EQ(dut_.counters("ALOHA_STATE").received, 1);
  EXPECT_EQ(dut_.counters("ALOHA_STATE").invalid, 0);
}

TEST_F(LcmNodeTest, MalformedMessagesAreCountedAndNeverDelivered) {
  arm_state_t nan_state = State(0);
  nan_state.position[0] = std::numeric_limits<double>::quiet_NaN();
  dut_.PublishAsIs("ALOHA_STATE", nan_state);
  // Bytes that are not an arm_state_t at all, and a truncated one.
  const uint8_t garbage[] = {1, 2, 3, 4, 5};
  dut_.lcm().publish("ALOHA_STATE", garbage, sizeof(garbage));
  std::vector<uint8_t> bytes(State(1).getEncodedSize());
  State(1).encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  dut_.lcm().publish("ALOHA_STATE", bytes.data(), static_cast<unsigned>(bytes.size() - 3));
  dut_.HandleFor(100);
  dut_.Drain();
  EXPECT_TRUE(received_.empty());
  EXPECT_EQ(dut_.counters("ALOHA_STATE").invalid, 3);
  EXPECT_EQ(dut_.MakeHeartbeat().invalid, 3);
}

TEST_F(LcmNodeTest, SeqGapsAreCountedAsDropped) {
  for (int64_t seq : {0, 1, 2, 5, 6, 10}) dut_.PublishAsIs("ALOHA_STATE", State(seq));
  dut_.HandleFor(100);
  EXPECT_EQ(received_.size(), 6u);
  EXPECT_EQ(dut_.counters("ALOHA_STATE").dropped, 2 + 3);
}

TEST_F(LcmNodeTest, PublishStampsIncreasingSeq) {
  arm_state_t msg = State(0);
  for (int i = 0; i < 3; ++i) dut_.Publish("ALOHA_STATE", &msg);
  dut_.HandleFor(100);
  ASSERT_EQ(received_.size(), 3u);
  EXPECT_EQ(received_[0].seq, 0);
  EXPECT_EQ(received_[2].seq, 2);
  EXPECT_EQ(dut_.counters("ALOHA_STATE").dropped, 0);
}

TEST_F(LcmNodeTest, HandlerExceptionsAreContainedAndCounted) {
  dut_.Subscribe<sim_control_t>("SIM_CONTROL", [](const sim_control_t&, const ReceiveInfo&) {
    throw std::runtime_error("boom");
  });
  sim_control_t control;
  control.utime = 1;
  control.command = sim_control_t::COMMAND_RESET;
  control.step_mode = sim_control_t::STEP_MODE_FAST;
  dut_.Publish("SIM_CONTROL", &control);
  EXPECT_NO_THROW(dut_.HandleFor(100));
  EXPECT_EQ(dut_.counters("SIM_CONTROL").errors, 1);
  EXPECT_EQ(dut_.MakeHeartbeat().errors, 1);
}

TEST_F(LcmNodeTest, HeartbeatCarriesStateCountersAndMetrics) {
  std::vector<service_heartbeat_t> beats;
  dut_.Subscribe<service_heartbeat_t>(
      "SERVICE_HEARTBEAT",
      [&beats](const service_heartbeat_t& msg, const ReceiveInfo&) { beats.push_back(msg); });
  dut_.SetState(service_heartbeat_t::STATE_DEGRADED, "camera top stale");
  dut_.SetMetric("fps_hz", 49.5);
  dut_.PublishAsIs("ALOHA_STATE", State(0));
  dut_.HandleFor(10);  // heartbeat due at start
  dut_.HandleFor(10);
  clock_.AdvanceNs(999'000'000);  // not yet 1 s
  dut_.HandleFor(10);
  clock_.AdvanceNs(1'000'000);
  dut_.HandleFor(10);
  dut_.Drain();
  ASSERT_EQ(beats.size(), 2u);
  const service_heartbeat_t& last = beats.back();
  EXPECT_EQ(last.service, "msact-test");
  EXPECT_EQ(+last.state, +service_heartbeat_t::STATE_DEGRADED);
  EXPECT_EQ(last.state_detail, "camera top stale");
  EXPECT_EQ(last.seq, 1);
  EXPECT_EQ(last.received, 1 + 1);  // the state message and the first heartbeat
  ASSERT_EQ(last.num_metrics, 1);
  EXPECT_EQ(last.metric_names[0], "fps_hz");
  EXPECT_DOUBLE_EQ(last.metric_values[0], 49.5);
  EXPECT_GT(last.pid, 0);
}

TEST(LcmNodeUrlTest, FlagWinsOverEnvironmentWinsOverDefault) {
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(ResolveLcmUrl(""), kDefaultLcmUrl);
  setenv("LCM_DEFAULT_URL", "udpm://239.255.76.67:7700?ttl=1", 1);
  EXPECT_EQ(ResolveLcmUrl(""), "udpm://239.255.76.67:7700?ttl=1");
  EXPECT_EQ(ResolveLcmUrl("memq://"), "memq://");
  unsetenv("LCM_DEFAULT_URL");
}

TEST(LcmNodeUrlTest, BadUrlThrows) { EXPECT_THROW(LcmNode("nonsense://", "msact-test"), LcmError); }

// #15.13: asking for more receive buffer than net.core.rmem_max made LCM warn in every
// process of a stack (six times in the quick start); the request is fitted to the host.
TEST(LcmUrlTest, RecvBufferRequestIsFittedToTheHostLimit) {
  EXPECT_EQ(FitRecvBufferToHost("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=16777216", 4194304),
            "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304");
  EXPECT_EQ(FitRecvBufferToHost("udpm://239.255.76.67:7667?recv_buf_size=16777216&ttl=1", 4194304),
            "udpm://239.255.76.67:7667?recv_buf_size=4194304&ttl=1");
  const std::string fits = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=1048576";
  EXPECT_EQ(FitRecvBufferToHost(fits, 4194304), fits);
  EXPECT_EQ(FitRecvBufferToHost("udpm://239.255.76.67:7667?ttl=0", 4194304),
            "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(FitRecvBufferToHost("memq://", 4194304), "memq://");
  EXPECT_EQ(FitRecvBufferToHost("udpm://239.255.76.67:7667?recv_buf_size=huge", 4194304),
            "udpm://239.255.76.67:7667?recv_buf_size=huge");
  EXPECT_EQ(FitRecvBufferToHost("udpm://239.255.76.67:7667?x_recv_buf_size=99999999", 4194304),
            "udpm://239.255.76.67:7667?x_recv_buf_size=99999999");
  EXPECT_EQ(FitRecvBufferToHost(fits, 0), fits) << "limit unknown";
}

}  // namespace
}  // namespace msact
