#include "services/policy/runtime/observation_assembler.h"

#include <gtest/gtest.h>

#include "tests/common/test_messages.h"

namespace msact::policy {
namespace {

image_t Frame(const std::string& camera, int64_t utime, int width = 8, int height = 6) {
  return testing::RgbFrame(camera, width, height, utime, 0, static_cast<uint8_t>(utime % 251));
}

arm_state_t State(int64_t utime, int64_t seq, int joints = 14) {
  arm_state_t m;
  m.utime = utime;
  m.seq = seq;
  m.num_joints = joints;
  m.position.assign(joints, 0.1 * seq);
  return m;
}

TEST(ObservationAssemblerTest, UsesNewestFramesAndCountsDropped) {
  ObservationAssembler dut({"top", "front"}, {100'000, 14, 8, 6});
  dut.OnFrame(Frame("top", 1'000'000));
  dut.OnFrame(Frame("top", 1'020'000));  // replaces an unused frame: dropped
  dut.OnFrame(Frame("front", 1'019'000));
  ASSERT_TRUE(dut.OnState(State(1'021'000, 7), 0));
  Observation obs;
  std::string camera;
  ASSERT_EQ(dut.Assemble(&obs, &camera), AssembleStatus::kReady);
  EXPECT_EQ(obs.state_seq, 7);
  EXPECT_EQ(obs.frames[0].utime, 1'020'000);
  EXPECT_EQ(obs.frames[1].camera_name, "front");
  EXPECT_EQ(dut.frames_dropped(), 1);
}

TEST(ObservationAssemblerTest, MissingAndStaleCamerasAreNamedNeverUsed) {
  ObservationAssembler dut({"top", "front"}, {100'000, 14, 0, 0});
  Observation obs;
  std::string camera;
  EXPECT_EQ(dut.Assemble(&obs, &camera), AssembleStatus::kNoState);
  dut.OnFrame(Frame("top", 1'000'000));
  dut.OnState(State(1'000'000, 1), 0);
  EXPECT_EQ(dut.Assemble(&obs, &camera), AssembleStatus::kMissingCamera);
  EXPECT_EQ(camera, "front");
  dut.OnFrame(Frame("front", 1'000'000));
  EXPECT_EQ(dut.Assemble(&obs, &camera), AssembleStatus::kReady);
  // The front camera goes silent while states continue.
  dut.OnFrame(Frame("top", 1'200'000));
  dut.OnState(State(1'200'000, 11), 0);
  EXPECT_EQ(dut.Assemble(&obs, &camera), AssembleStatus::kStaleCamera);
  EXPECT_EQ(camera, "front");
  dut.OnFrame(Frame("front", 1'195'000));  // and comes back
  EXPECT_EQ(dut.Assemble(&obs, &camera), AssembleStatus::kReady);
}

TEST(ObservationAssemblerTest, UnusableInputsAreCountedInvalid) {
  ObservationAssembler dut({"top"}, {100'000, 14, 8, 6});
  dut.OnFrame(Frame("top", 1, 16, 12));          // wrong size
  dut.OnFrame(Frame("left_wrist", 1));           // not a camera of the checkpoint
  EXPECT_FALSE(dut.OnState(State(1, 1, 7), 0));  // wrong joint count
  EXPECT_EQ(dut.invalid_inputs(), 3);
  EXPECT_FALSE(dut.has_state());
}

}  // namespace
}  // namespace msact::policy
