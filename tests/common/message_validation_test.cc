#include "services/common/message_validation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/common/test_messages.h"

namespace msact {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

arm_state_t ValidState() {
  arm_state_t m{};
  m.utime = 1;
  m.seq = 0;
  m.num_joints = 2;
  m.joint_names = {"a", "b"};
  m.position = {0, 1};
  m.velocity = {0, 0};
  m.effort = {0, 0};
  m.status = arm_state_t::STATUS_OK;
  return m;
}

image_t ValidRgb() { return testing::RgbFrame("top", 2, 2, /*utime=*/1); }

TEST(MessageValidationTest, ValidMessagesPass) {
  EXPECT_EQ(Validate(ValidState()), "");
  EXPECT_EQ(Validate(ValidRgb()), "");
}

TEST(MessageValidationTest, LengthMismatchIsRejected) {
  arm_state_t state = ValidState();
  state.position.push_back(3);
  EXPECT_NE(Validate(state), "");
  state = ValidState();
  state.num_joints = 3;
  EXPECT_NE(Validate(state), "");

  image_t image = ValidRgb();
  image.size = 13;
  EXPECT_NE(Validate(image), "");
  image = ValidRgb();
  image.height = 3;  // data too short for 3 rows
  EXPECT_NE(Validate(image), "");

  // A stride whose 32-bit product with the rows wraps to fit a tiny payload (found by an
  // attacker: it segfaulted the recorder and the policy).
  image = ValidRgb();
  image.width = 160;
  image.height = 120;
  image.row_stride = 36'092'163;  // 36,092,163 * 119 = 2^32 + 101 -> "101 + 480 bytes"
  image.size = 581;
  image.data.assign(581, 0);
  EXPECT_NE(Validate(image), "");
  image.width = 640;
  image.height = 480;
  image.row_stride = 1 << 30;
  image.size = 640 * 3;
  image.data.assign(640 * 3, 0);
  EXPECT_NE(Validate(image), "");
  image = ValidRgb();
  image.row_stride = 13;  // longer than all the data
  EXPECT_NE(Validate(image), "");

  action_chunk_t chunk;
  chunk.utime = 1;
  chunk.step_period_us = 20000;
  chunk.num_steps = 2;
  chunk.num_joints = 2;
  chunk.actions = {{1, 2}, {3}};
  EXPECT_NE(Validate(chunk), "");
  chunk.actions = {{1, 2}, {3, 4}};
  EXPECT_EQ(Validate(chunk), "");
}

TEST(MessageValidationTest, NonFiniteNumbersAreRejected) {
  arm_state_t state = ValidState();
  state.velocity[1] = kNaN;
  EXPECT_NE(Validate(state), "");
  state = ValidState();
  state.position[0] = std::numeric_limits<double>::infinity();
  EXPECT_NE(Validate(state), "");

  arm_command_t command;
  command.utime = 1;
  command.num_joints = 1;
  command.position = {kNaN};
  command.auth_size = 0;
  EXPECT_NE(Validate(command), "");
  command.position = {0.5};
  EXPECT_EQ(Validate(command), "");

  action_chunk_t chunk;
  chunk.utime = 1;
  chunk.step_period_us = 20000;
  chunk.num_steps = 1;
  chunk.num_joints = 2;
  chunk.actions = {{1, kNaN}};
  EXPECT_NE(Validate(chunk), "");
}

TEST(MessageValidationTest, UnknownEnumValuesAreRejected) {
  image_t image = ValidRgb();
  image.pixel_format = 9;
  EXPECT_NE(Validate(image), "");

  arm_state_t state = ValidState();
  state.status = 3;
  EXPECT_NE(Validate(state), "");

  sim_control_t control;
  control.utime = 1;
  control.command = sim_control_t::COMMAND_RESET;
  control.step_mode = sim_control_t::STEP_MODE_LOCKSTEP;
  EXPECT_EQ(Validate(control), "");
  control.command = 0;
  EXPECT_NE(Validate(control), "");
  control.command = sim_control_t::COMMAND_RESET;
  control.step_mode = 7;
  EXPECT_NE(Validate(control), "");

  recorder_control_t recorder;
  recorder.utime = 1;
  recorder.command = 4;
  recorder.episode_index = -1;
  recorder.duration_s = 0;
  EXPECT_NE(Validate(recorder), "");

  sim_task_status_t status;
  status.utime = 1;
  status.reward_stage = 5;
  status.max_reward_stage = 0;
  status.step_mode = 0;
  EXPECT_NE(Validate(status), "");
}

TEST(MessageValidationTest, SizesBeyondLimitsAreRejected) {
  arm_state_t state = ValidState();
  state.num_joints = MessageLimits::kMaxJoints + 1;
  state.joint_names.assign(state.num_joints, "j");
  state.position.assign(state.num_joints, 0);
  state.velocity = state.position;
  state.effort = state.position;
  EXPECT_NE(Validate(state), "");

  image_t image = ValidRgb();
  image.width = MessageLimits::kMaxImageSidePx + 1;
  EXPECT_NE(Validate(image), "");

  image = ValidRgb();
  image.pixel_format = image_t::PIXEL_FORMAT_JPEG;
  EXPECT_NE(Validate(image), "");  // no SOI marker
  image.data[0] = 0xFF;
  image.data[1] = 0xD8;
  EXPECT_EQ(Validate(image), "");

  arm_command_t command;
  command.utime = 1;
  command.num_joints = 1;
  command.position = {0};
  command.auth_size = 16;  // an HMAC-SHA256 is 32 bytes
  command.auth.assign(16, 0);
  EXPECT_NE(Validate(command), "");
}

TEST(MessageValidationTest, AttentionPointShapesAreChecked) {
  attention_points_t m = testing::AttentionPoints("top", 640, 480, 1, {{320.f, 240.f}}, 2);
  m.utime = 1;
  EXPECT_EQ(Validate(m), "");
  m.frame_utime.clear();
  EXPECT_NE(Validate(m), "");
  m.frame_utime = {1};
  m.future_xy[0].pop_back();
  EXPECT_NE(Validate(m), "");
  m.future_xy = {{{{0.5f, 0.5f}}, {{std::nanf(""), 0.5f}}}};
  EXPECT_NE(Validate(m), "");
}

TEST(MessageValidationTest, ModalityAttentionNeedsCountsAndFiniteIntensities) {
  modality_attention_t m{};
  m.utime = 1;
  m.num_modalities = 2;
  m.modality_names = {"latent", "camera"};
  m.token_counts = {1, 20};
  m.intensity = {0.5f, 0.025f};
  EXPECT_EQ(Validate(m), "");
  m.intensity[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(Validate(m), "");
  m.intensity[1] = -0.1f;
  EXPECT_NE(Validate(m), "");
  m.intensity[1] = 0.025f;
  m.token_counts[0] = 0;
  EXPECT_NE(Validate(m), "");
  m.token_counts = {1};
  EXPECT_NE(Validate(m), "");
}

}  // namespace
}  // namespace msact
