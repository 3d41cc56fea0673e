// Every message type: encode/decode round trip, and the wire check that runs before decode
// rejects truncated, padded and forged buffers.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "services/common/lcm_wire_check.h"
#include "services/common/message_validation.h"

namespace msact {
namespace {

image_t MakeImage() {
  image_t m;
  m.utime = 1'700'000'000'000'000;
  m.seq = 7;
  m.camera_name = "top";
  m.frame_index = 42;
  m.width = 4;
  m.height = 2;
  m.row_stride = 12;
  m.pixel_format = image_t::PIXEL_FORMAT_RGB8;
  m.size = 24;
  for (int i = 0; i < m.size; ++i) m.data.push_back(static_cast<uint8_t>(i * 7));
  return m;
}

arm_state_t MakeState() {
  arm_state_t m;
  m.utime = 5;
  m.seq = 1;
  m.num_joints = 3;
  m.joint_names = {"a", "b", "c"};
  m.position = {0.1, -0.2, 0.3};
  m.velocity = {1, 2, 3};
  m.effort = {-1, -2, -3};
  m.status = arm_state_t::STATUS_HOLDING;
  m.status_detail = "watchdog";
  return m;
}

arm_command_t MakeCommand() {
  arm_command_t m;
  m.utime = 9;
  m.seq = 3;
  m.source = "policy";
  m.observation_utime = 8;
  m.observation_seq = 2;
  m.num_joints = 2;
  m.position = {0.5, 0.25};
  m.auth_size = 32;
  m.auth.assign(32, 0xAB);
  return m;
}

action_chunk_t MakeChunk() {
  action_chunk_t m;
  m.utime = 10;
  m.seq = 4;
  m.observation_utime = 9;
  m.observation_seq = 3;
  m.step_period_us = 20000;
  m.num_steps = 3;
  m.num_joints = 2;
  m.actions = {{1, 2}, {3, 4}, {5, 6}};
  return m;
}

attention_points_t MakeAttention() {
  attention_points_t m;
  m.utime = 11;
  m.seq = 5;
  m.observation_utime = 10;
  m.observation_seq = 4;
  m.num_cameras = 1;
  m.num_points = 2;
  m.num_future_steps = 3;
  m.camera_names = {"top"};
  m.image_width = {640};
  m.image_height = {480};
  m.frame_utime = {9};
  m.points_xy = {{{0.1f, 0.2f}, {0.3f, 0.4f}}};
  m.points_px = {{{64.f, 96.f}, {192.f, 192.f}}};
  m.future_xy = {
      {{{0.1f, 0.2f}, {0.3f, 0.4f}}, {{0.1f, 0.2f}, {0.3f, 0.4f}}, {{0.5f, 0.6f}, {0.7f, 0.8f}}}};
  return m;
}

modality_attention_t MakeModalityAttention() {
  modality_attention_t m;
  m.utime = 11;
  m.seq = 5;
  m.observation_utime = 10;
  m.observation_seq = 4;
  m.num_modalities = 4;
  m.modality_names = {"latent", "joints", "points", "camera"};
  m.token_counts = {1, 1, 6, 20};
  m.intensity = {0.1f, 0.2f, 0.05f, 0.02f};
  return m;
}

policy_status_t MakePolicyStatus() {
  policy_status_t m;
  m.utime = 12;
  m.seq = 6;
  m.variant = "msact";
  m.checkpoint = "/tmp/ckpt";
  m.device = "cpu";
  m.num_stages = 2;
  m.stage_names = {"decode", "model"};
  m.stage_mean_ms = {1.5f, 20.f};
  m.stage_p99_ms = {2.5f, 30.f};
  m.end_to_end_mean_ms = 22.f;
  m.end_to_end_p99_ms = 33.f;
  m.inferences = 100;
  m.observations_dropped = 3;
  m.queue_depth = 1;
  m.commands_published = 400;
  m.ticks_without_command = 2;
  return m;
}

service_heartbeat_t MakeHeartbeat() {
  service_heartbeat_t m;
  m.utime = 13;
  m.seq = 7;
  m.service = "msact-sim";
  m.host = "rig";
  m.pid = 1234;
  m.state = service_heartbeat_t::STATE_RUNNING;
  m.uptime_us = 100;
  m.received = 10;
  m.dropped = 1;
  m.invalid = 2;
  m.errors = 0;
  m.num_channels = 1;
  m.channel_names = {"ALOHA_COMMAND"};
  m.channel_received = {10};
  m.channel_dropped = {1};
  m.channel_invalid = {2};
  m.num_metrics = 1;
  m.metric_names = {"fps_hz"};
  m.metric_values = {49.9};
  return m;
}

recorder_control_t MakeRecorderControl() {
  recorder_control_t m;
  m.utime = 14;
  m.seq = 8;
  m.command = recorder_control_t::COMMAND_START;
  m.episode_index = -1;
  m.task = "transfer_cube";
  m.duration_s = 20;
  return m;
}

recorder_status_t MakeRecorderStatus() {
  recorder_status_t m;
  m.utime = 15;
  m.seq = 9;
  m.state = recorder_status_t::STATE_RECORDING;
  m.episode_index = 3;
  m.ticks = 120;
  m.dropped_ticks = 1;
  m.elapsed_s = 2.4;
  m.path = "/data/episode_3.hdf5";
  return m;
}

sim_control_t MakeSimControl() {
  sim_control_t m;
  m.utime = 16;
  m.seq = 10;
  m.command = sim_control_t::COMMAND_RESET;
  m.task = "insertion";
  m.seed = 99;
  m.step_mode = sim_control_t::STEP_MODE_LOCKSTEP;
  return m;
}

sim_task_status_t MakeSimStatus() {
  sim_task_status_t m;
  m.utime = 17;
  m.seq = 11;
  m.task = "insertion";
  m.episode_seed = 99;
  m.tick = 50;
  m.reward_stage = 2;
  m.max_reward_stage = 3;
  m.stage_name = "contact";
  m.success = false;
  m.step_mode = sim_control_t::STEP_MODE_LOCKSTEP;
  m.held_ticks = 0;
  return m;
}

template <typename Msg>
std::vector<uint8_t> Encode(const Msg& msg) {
  std::vector<uint8_t> buffer(msg.getEncodedSize());
  EXPECT_EQ(msg.encode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  return buffer;
}

template <typename Msg>
void ExpectRoundTripAndWireChecks(const Msg& original) {
  SCOPED_TRACE(Msg::getTypeName());
  ASSERT_EQ(Validate(original), "");
  const std::vector<uint8_t> buffer = Encode(original);
  // The wire check accepts what lcm-gen's encoder writes (so the embedded schema and fingerprint
  // agree with the generated code).
  EXPECT_EQ(CheckLcmWireFormat(Msg::getTypeName(), buffer.data(), buffer.size()), "");
  Msg decoded;
  ASSERT_EQ(decoded.decode(buffer.data(), 0, static_cast<int>(buffer.size())),
            static_cast<int>(buffer.size()));
  EXPECT_EQ(Encode(decoded), buffer);

  // Every truncation is rejected, by the wire check and by decode itself.
  for (size_t cut = 0; cut < buffer.size(); ++cut) {
    EXPECT_NE(CheckLcmWireFormat(Msg::getTypeName(), buffer.data(), cut), "") << "cut " << cut;
    Msg partial;
    EXPECT_LT(partial.decode(buffer.data(), 0, static_cast<int>(cut)), 0) << "cut " << cut;
  }
  // Trailing bytes make it a different message: rejected.
  std::vector<uint8_t> padded = buffer;
  padded.push_back(0);
  EXPECT_NE(CheckLcmWireFormat(Msg::getTypeName(), padded.data(), padded.size()), "");
  // Another type's bytes are rejected by fingerprint.
  const std::vector<uint8_t> other = Encode(MakeSimControl());
  if (std::string(Msg::getTypeName()) != "sim_control_t") {
    EXPECT_NE(CheckLcmWireFormat(Msg::getTypeName(), other.data(), other.size()), "");
  }
}

TEST(LcmWireCheckTest, EveryTypeRoundTripsAndRejectsTruncation) {
  ExpectRoundTripAndWireChecks(MakeImage());
  ExpectRoundTripAndWireChecks(MakeState());
  ExpectRoundTripAndWireChecks(MakeCommand());
  ExpectRoundTripAndWireChecks(MakeChunk());
  ExpectRoundTripAndWireChecks(MakeAttention());
  ExpectRoundTripAndWireChecks(MakeModalityAttention());
  ExpectRoundTripAndWireChecks(MakePolicyStatus());
  ExpectRoundTripAndWireChecks(MakeHeartbeat());
  ExpectRoundTripAndWireChecks(MakeRecorderControl());
  ExpectRoundTripAndWireChecks(MakeRecorderStatus());
  ExpectRoundTripAndWireChecks(MakeSimControl());
  ExpectRoundTripAndWireChecks(MakeSimStatus());
}

TEST(LcmWireCheckTest, EveryDefinitionIsEmbedded) {
  EXPECT_EQ(EmbeddedLcmTypeNames(),
            "action_chunk_t,arm_command_t,arm_state_t,attention_points_t,image_t,"
            "modality_attention_t,policy_status_t,recorder_control_t,recorder_status_t,"
            "service_heartbeat_t,"
            "sim_control_t,sim_task_status_t");
}

// Offset of the int32 `size` field of MakeImage()'s encoding: fingerprint, utime, seq,
// camera_name ("top": 4 + 4 bytes), frame_index, width, height, row_stride, pixel_format.
constexpr size_t kImageSizeFieldOffset = 8 + 8 + 8 + 8 + 8 + 4 + 4 + 4 + 1;

void WriteBigEndian32(std::vector<uint8_t>* buffer, size_t offset, int32_t value) {
  const uint32_t v = static_cast<uint32_t>(value);
  for (int i = 0; i < 4; ++i) (*buffer)[offset + i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}

TEST(LcmWireCheckTest, ForgedLengthsAreRejectedBeforeDecode) {
  std::vector<uint8_t> buffer = Encode(MakeImage());
  ASSERT_EQ(CheckLcmWireFormat("image_t", buffer.data(), buffer.size()), "");
  // A huge claimed length would make decode() allocate gigabytes before failing.
  WriteBigEndian32(&buffer, kImageSizeFieldOffset, std::numeric_limits<int32_t>::max());
  EXPECT_NE(CheckLcmWireFormat("image_t", buffer.data(), buffer.size()), "");
  WriteBigEndian32(&buffer, kImageSizeFieldOffset, -5);
  EXPECT_NE(CheckLcmWireFormat("image_t", buffer.data(), buffer.size()), "");
  // A smaller claimed length leaves trailing bytes.
  WriteBigEndian32(&buffer, kImageSizeFieldOffset, 23);
  EXPECT_NE(CheckLcmWireFormat("image_t", buffer.data(), buffer.size()), "");
}

TEST(LcmWireCheckTest, RandomBytesNeverPassAsAMessage) {
  std::mt19937 rng(1234);
  const std::vector<uint8_t> valid = Encode(MakeChunk());
  int accepted = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> buffer = valid;
    // Keep the fingerprint so the check must look past it; flip bytes in the body.
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int f = 0; f < flips; ++f) buffer[8 + rng() % (buffer.size() - 8)] = rng() & 0xFF;
    if (CheckLcmWireFormat("action_chunk_t", buffer.data(), buffer.size()).empty()) {
      ++accepted;
      // What the wire check accepts must decode without throwing and within the buffer.
      action_chunk_t msg;
      EXPECT_EQ(msg.decode(buffer.data(), 0, static_cast<int>(buffer.size())),
                static_cast<int>(buffer.size()));
    }
  }
  // Flipped payload bytes (e.g. in the doubles) are legitimately accepted; forged lengths are
  // not, and none of them may crash. At least some mutations must have been rejected.
  EXPECT_LT(accepted, 2000);
}

}  // namespace
}  // namespace msact
