#include "services/policy/runtime/policy_service.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>

#include "msact/action_chunk_t.hpp"
#include "msact/arm_command_t.hpp"
#include "msact/attention_points_t.hpp"
#include "tests/common/test_messages.h"
#include "tests/policy/runtime/inference_gate.h"

namespace msact::policy {
namespace {

constexpr int kSteps = 5;
constexpr int kJoints = 14;

// Chunk row i = qpos + 0.01 i; two attention points at fixed places.
class FakeBackend final : public PolicyBackend {
 public:
  InferenceResult Infer(const Observation& observation) override {
    gate.Pass(observation.state_seq);  // open unless a test closes it
    InferenceResult r;
    r.num_steps = steps;
    r.num_joints = kJoints;
    for (int i = 0; i < steps; ++i) {
      for (int j = 0; j < kJoints; ++j) r.actions.push_back(observation.qpos[j] + 0.01 * i);
    }
    r.current_points = {{0.25f, 0.5f, 0.75f, 1.0f}};
    r.future_points = {std::vector<float>(steps * 2 * 2, 0.5f)};
    ++calls;
    return r;
  }
  const std::vector<std::string>& camera_names() const override { return cameras_; }
  const std::vector<std::string>& attention_camera_names() const override { return cameras_; }
  int num_joints() const override { return kJoints; }
  int num_points() const override { return 2; }
  std::string variant() const override { return "fake"; }
  std::string device() const override { return "cpu"; }
  /// Closed by a test, it finishes an inference only when the test releases one: "slow" in
  /// ticks, not in wall-clock time.
  InferenceGate gate{/*closed=*/false};
  int steps = kSteps;  ///< chunk length K
  std::atomic<int> calls{0};

 private:
  std::vector<std::string> cameras_{"top"};
};

class PolicyServiceTest : public ::testing::Test {
 protected:
  void Start(AnswerMode mode) {
    PolicyServiceConfig config;
    config.answer = mode;
    dut_ = std::make_unique<PolicyService>(config, &backend_, &node_, &service_clock_);
    node_.Subscribe<arm_command_t>(
        "ALOHA_COMMAND",
        [this](const arm_command_t& m, const ReceiveInfo&) { commands_.push_back(m); });
    node_.Subscribe<attention_points_t>(
        "POLICY_ATTENTION",
        [this](const attention_points_t& m, const ReceiveInfo&) { attention_.push_back(m); });
    node_.Subscribe<action_chunk_t>(
        "POLICY_CHUNK",
        [this](const action_chunk_t& m, const ReceiveInfo&) { chunks_.push_back(m); });
  }

  // `utime` -1: 20 ms per seq.
  void PublishTick(int64_t seq, bool with_frame = true, int64_t utime = -1) {
    if (utime < 0) utime = 1'000'000'000 + seq * 20'000;
    if (with_frame) {
      // Published as is, so every field must be set: the factory's frame is well-formed (an
      // uninitialised seq was rejected as negative once in a while).
      const image_t frame = testing::RgbFrame("top", 8, 6, utime - 2000, seq, 128);
      node_.PublishAsIs("CAMERA_TOP", frame);
    }
    arm_state_t state{};
    state.utime = utime;
    state.seq = seq;
    state.num_joints = kJoints;
    state.joint_names.assign(kJoints, "j");
    state.position.assign(kJoints, 0.5);
    state.velocity.assign(kJoints, 0);
    state.effort.assign(kJoints, 0);
    state.status = arm_state_t::STATUS_OK;
    node_.PublishAsIs("ALOHA_STATE", state);
  }

  // Polls until `done` or 3 s.
  bool PollUntil(const std::function<bool()>& done) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (!done() && std::chrono::steady_clock::now() < deadline) dut_->Poll(5);
    return done();
  }

  // Waits until every inference the service started has finished and been handled, so that
  // what follows does not depend on how fast the worker thread runs on a loaded machine.
  void Settle() {
    PollUntil([&] {
      return dut_->MakeStatus().queue_depth == 0 && dut_->inferences() == backend_.calls.load();
    });
  }

  // The service's clock: its time moves only when a test moves it. The inference worker and
  // the polling deadlines run in real time.
  FakeClock service_clock_;
  LcmNode node_{"memq://", "policy-test"};
  FakeBackend backend_;
  std::unique_ptr<PolicyService> dut_;
  std::vector<arm_command_t> commands_;
  std::vector<attention_points_t> attention_;
  std::vector<action_chunk_t> chunks_;
};

TEST_F(PolicyServiceTest, WaitModeAnswersEveryTickWithItsOwnObservation) {
  Start(AnswerMode::kWait);
  for (int64_t seq = 0; seq < 10; ++seq) {
    PublishTick(seq);
    ASSERT_TRUE(PollUntil([&] { return commands_.size() == static_cast<size_t>(seq + 1); }))
        << "no answer for tick " << seq;
    EXPECT_EQ(commands_.back().observation_seq, seq);
    EXPECT_EQ(commands_.back().observation_utime, 1'000'000'000 + seq * 20'000);
  }
  // Tick 1 ensembles chunk 0's row 1 (0.51, oldest, weight 1) and chunk 1's row 0 (0.50).
  const double w = std::exp(-0.01);
  EXPECT_NEAR(commands_[1].position[3], (0.51 + w * 0.50) / (1 + w), 1e-9);
  EXPECT_EQ(dut_->inferences(), 10);
  ASSERT_FALSE(chunks_.empty());
  EXPECT_EQ(chunks_.back().num_steps, kSteps);
}

// An inference that takes four ticks (the gated backend finishes one per four states): every
// tick after the first chunk is still answered from the chunk in hand, and the observations
// that arrived while the backend was busy are dropped for the newest.
TEST_F(PolicyServiceTest, SlowInferenceStillAnswersEveryTick) {
  backend_.gate.Close();
  backend_.steps = 20;  // a chunk outlasts several inferences, as K = 100 does on a real rig
  Start(AnswerMode::kImmediate);
  constexpr int64_t kTicks = 30, kTicksPerInference = 4;
  for (int64_t seq = 0; seq < kTicks; ++seq) {
    PublishTick(seq);
    dut_->Poll(0);
    if (seq % kTicksPerInference == kTicksPerInference - 1) {
      const int64_t before = dut_->inferences();
      backend_.gate.Release();
      ASSERT_TRUE(PollUntil([&] { return dut_->inferences() > before; })) << "tick " << seq;
    }
  }
  backend_.gate.Open();
  ASSERT_FALSE(commands_.empty());
  EXPECT_LE(commands_.front().observation_seq, kTicksPerInference) << "from the first chunk on";
  EXPECT_EQ(commands_.back().observation_seq, kTicks - 1);
  for (size_t i = 1; i < commands_.size(); ++i) {
    EXPECT_EQ(commands_[i].observation_seq, commands_[i - 1].observation_seq + 1)
        << "a tick went unanswered after the first chunk";
  }
  EXPECT_EQ(dut_->inferences(), kTicks / kTicksPerInference);
  EXPECT_GT(dut_->observations_dropped(), 0);
}

TEST_F(PolicyServiceTest, StaleCameraStopsCommandsUntilItReturns) {
  Start(AnswerMode::kImmediate);
  auto run_ticks = [&](int64_t first, int64_t count, bool frames) {
    for (int64_t seq = first; seq < first + count; ++seq) {
      PublishTick(seq, frames);
      dut_->Poll(0);
      Settle();
    }
  };
  run_ticks(0, 10, true);
  EXPECT_EQ(commands_.size(), 9u);  // every tick after the first chunk
  run_ticks(10, 15, false);         // the camera goes silent for 300 ms
  // Frames up to 100 ms old are still used (ticks 10..14); none after that.
  for (const auto& c : commands_) EXPECT_LT(c.observation_seq, 15);
  const int64_t without = dut_->ticks_without_command();
  EXPECT_GE(without, 10);
  run_ticks(25, 5, true);
  // Tick 25 waits for its own chunk (the old ones ended at tick 17); 26 onwards are answered.
  EXPECT_EQ(commands_.back().observation_seq, 29);
}

// #15.13: a second ALOHA_STATE publisher halved the command rate (every one of its states, out
// of order, reset the ensemble). The policy follows one publisher, says so, and takes over the
// other's timeline only once the followed one has stopped.
TEST_F(PolicyServiceTest, FollowsOneStatePublisherAndTakesOverWhenItStops) {
  Start(AnswerMode::kImmediate);
  const int64_t other_utime = 2'000'000'000;  // the other rig's clock; its seq starts at 0
  for (int64_t k = 0; k < 20; ++k) {
    PublishTick(1000 + k);
    PublishTick(k, false, other_utime + k * 20'000);
    dut_->Poll(0);
    Settle();
  }
  EXPECT_EQ(dut_->states_from_other_publisher(), 20);
  EXPECT_EQ(commands_.size(), 19u) << "every tick of the followed publisher after the first";
  for (const auto& c : commands_) EXPECT_GE(c.observation_seq, 1000);

  service_clock_.AdvanceNs(250'000'000);  // the followed publisher stopped
  for (int64_t k = 20; k < 30; ++k) {
    PublishTick(k, true, other_utime + k * 20'000);
    dut_->Poll(0);
    Settle();
  }
  EXPECT_EQ(commands_.back().observation_seq, 29) << "the remaining publisher is followed";
  EXPECT_EQ(dut_->states_from_other_publisher(), 20);
}

TEST_F(PolicyServiceTest, MalformedFloodIsCountedAndNeverStopsTheService) {
  Start(AnswerMode::kWait);
  const uint8_t garbage[] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  for (int i = 0; i < 100; ++i) {
    for (const char* channel : {"ALOHA_STATE", "CAMERA_TOP", "SIM_TASK_STATUS"}) {
      node_.lcm().publish(channel, garbage, sizeof(garbage));
    }
    dut_->Poll(0);
  }
  arm_state_t short_state;
  short_state.utime = 1;
  short_state.num_joints = 3;
  short_state.joint_names.assign(3, "j");
  short_state.position.assign(3, 0);
  short_state.velocity.assign(3, 0);
  short_state.effort.assign(3, 0);
  node_.PublishAsIs("ALOHA_STATE", short_state);
  dut_->Poll(0);
  EXPECT_GE(node_.totals().invalid, 300);
  EXPECT_TRUE(commands_.empty());
  PublishTick(0);
  ASSERT_TRUE(PollUntil([&] { return !commands_.empty(); }));
  EXPECT_EQ(commands_.back().num_joints, kJoints);
}

TEST_F(PolicyServiceTest, AttentionPointsCarryNormalisedAndPixelCoordinates) {
  Start(AnswerMode::kWait);
  PublishTick(0);
  ASSERT_TRUE(PollUntil([&] { return !attention_.empty(); }));
  const attention_points_t& a = attention_.back();
  ASSERT_EQ(a.num_cameras, 1);
  EXPECT_EQ(a.camera_names[0], "top");
  EXPECT_EQ(a.image_width[0], 8);
  EXPECT_FLOAT_EQ(a.points_xy[0][1][0], 0.75f);
  EXPECT_FLOAT_EQ(a.points_px[0][1][0], 0.75f * 7);
  EXPECT_FLOAT_EQ(a.points_px[0][1][1], 1.0f * 5);
  EXPECT_EQ(a.num_future_steps, kSteps);
  // The capture time of the frame the points were computed on (the state's is 2 ms later),
  // so a viewer draws them over that frame.
  EXPECT_EQ(a.frame_utime[0], 1'000'000'000 - 2000);
  EXPECT_EQ(a.observation_utime, 1'000'000'000);
}

}  // namespace
}  // namespace msact::policy
