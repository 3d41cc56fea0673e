#include "services/recorder/recorder_service.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "tests/recorder/recorder_fixture.h"

namespace msact::recorder {
namespace {

namespace fs = std::filesystem;
using namespace test_traffic;

class RecorderServiceTest : public RecorderFixture {
 protected:
  void SetUp() override {
    RecorderConfig config = Config();
    config.alignment.camera_names = {"top"};
    recorder_ = std::make_unique<Recorder>(config);
    dut_ = std::make_unique<RecorderService>(&node_, recorder_.get());
    node_.Subscribe<recorder_status_t>(
        kRecorderStatusChannel,
        [this](const recorder_status_t& m, const ReceiveInfo&) { statuses_.push_back(m); });
  }

  void PublishTicks(int n) {
    for (int i = 0; i < n; ++i, ++k_) {
      const int64_t utime = clock_.NowUtime();
      image_t frame = Frame(&codec_, k_, 0, "top", kWidth, kHeight, false, utime);
      arm_state_t state = State(k_, utime);
      arm_command_t command = Command(k_, utime);
      node_.Publish("CAMERA_TOP", &frame);
      node_.Publish(kStateChannel, &state);
      node_.Publish(kCommandChannel, &command);
      clock_.AdvanceNs(kPeriodUs * 1000);
      dut_->Poll(0);
    }
  }

  FakeClock clock_;
  LcmNode node_{"memq://", "recorder-service-test", &clock_};
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<RecorderService> dut_;
  std::vector<recorder_status_t> statuses_;
  int64_t k_ = 0;
};

TEST_F(RecorderServiceTest, ControlMessagesDriveEpisodesAndStatusIsPublished) {
  PublishTicks(3);
  recorder_control_t control{};
  control.command = recorder_control_t::COMMAND_START;
  control.episode_index = -1;
  control.duration_s = 0.2;
  node_.Publish(kRecorderControlChannel, &control);
  PublishTicks(60);  // 10 ticks recorded, then idle for a second: a periodic status
  node_.Drain();
  ASSERT_FALSE(statuses_.empty());
  bool saw_recording = false;
  for (const auto& status : statuses_) {
    saw_recording |= status.state == recorder_status_t::STATE_RECORDING;
  }
  EXPECT_TRUE(saw_recording);
  EXPECT_EQ(+statuses_.back().state, +recorder_status_t::STATE_IDLE);
  EXPECT_EQ(statuses_.back().episode_index, 0);
  EXPECT_GE(statuses_.size(), 3u) << "on each change and at 1 Hz";
  std::optional<EpisodeResult> result = recorder_->TakeResult();
  ASSERT_TRUE(result && result->kept);
  EXPECT_EQ(EpisodeReader(result->path).num_ticks(), 10);

  // Malformed input is counted, never fatal.
  arm_state_t bad = State(999, clock_.NowUtime());
  bad.num_joints = 3;
  bad.joint_names.resize(3);
  bad.position.resize(3);
  bad.velocity.resize(3);
  bad.effort.resize(3);
  node_.Publish(kStateChannel, &bad);
  dut_->Poll(0);
  EXPECT_EQ(recorder_->rejected_messages(), 1);
  const service_heartbeat_t beat = node_.MakeHeartbeat();
  EXPECT_EQ(+beat.state, +service_heartbeat_t::STATE_RUNNING);
}

}  // namespace
}  // namespace msact::recorder
