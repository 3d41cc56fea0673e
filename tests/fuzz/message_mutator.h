#pragma once

// Hostile LCM traffic for the fuzz tests: well-formed messages with hostile field values (the
// kind that crashed services: strides, sizes, counts, NaN, clocks), and encoded bytes cut,
// flipped and overwritten (lengths, fingerprints, truncations).

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "msact/action_chunk_t.hpp"
#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "msact/image_t.hpp"
#include "msact/recorder_control_t.hpp"
#include "msact/service_heartbeat_t.hpp"
#include "msact/sim_control_t.hpp"
#include "msact/sim_task_status_t.hpp"

namespace msact::fuzz {

/// One message to publish: a channel and its bytes.
struct Datagram {
  std::string channel;
  std::vector<uint8_t> bytes;
};

/// Draws hostile messages for every channel a service subscribes to. Deterministic per seed.
class MessageMutator {
 public:
  explicit MessageMutator(uint32_t seed) : random_(seed) {}

  Datagram Next() {
    Datagram datagram;
    switch (Pick(8)) {
      case 0:
        datagram = Encode(Pick(2) ? "ALOHA_STATE" : "ALOHA_LEADER_STATE", State());
        break;
      case 1:
        datagram = Encode("ALOHA_COMMAND", Command());
        break;
      case 2:
        datagram = Encode("CAMERA_TOP", Image());
        break;
      case 3:
        datagram = Encode("POLICY_CHUNK", Chunk());
        break;
      case 4:
        datagram = Encode("RECORDER_CONTROL", RecorderControl());
        break;
      case 5:
        datagram = Encode("SIM_CONTROL", SimControl());
        break;
      case 6:
        datagram = Encode("SIM_TASK_STATUS", TaskStatus());
        break;
      default:
        datagram = Encode("SERVICE_HEARTBEAT", Heartbeat());
        break;
    }
    if (Pick(2) == 0) MutateBytes(&datagram.bytes);
    return datagram;
  }

 private:
  int Pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(random_); }

  int64_t Int64() {
    static const int64_t kValues[] = {0,
                                      -1,
                                      1,
                                      std::numeric_limits<int64_t>::min(),
                                      std::numeric_limits<int64_t>::max(),
                                      1'000'000'000'000'000,
                                      -1'000'000'000'000'000};
    return Pick(3) == 0 ? static_cast<int64_t>(random_()) << 20 : kValues[Pick(7)];
  }
  int32_t Int32() {
    static const int32_t kValues[] = {0,
                                      -1,
                                      1,
                                      2,
                                      3,
                                      14,
                                      160,
                                      480,
                                      640,
                                      36'092'163,
                                      std::numeric_limits<int32_t>::min(),
                                      std::numeric_limits<int32_t>::max()};
    return kValues[Pick(12)];
  }
  double Double() {
    static const double kValues[] = {0.0,
                                     0.5,
                                     -3.0,
                                     3e38,
                                     -1e308,
                                     std::numeric_limits<double>::quiet_NaN(),
                                     std::numeric_limits<double>::infinity(),
                                     -std::numeric_limits<double>::infinity(),
                                     std::numeric_limits<double>::denorm_min()};
    return kValues[Pick(9)];
  }
  // Mostly the real joint count, sometimes one that does not match the rig, or a huge one.
  int32_t Count() {
    static const int32_t kValues[] = {14, 14, 14, 0, 1, 13, 15, 7, 4000};
    return kValues[Pick(9)];
  }
  std::string Text() {
    switch (Pick(4)) {
      case 0:
        return "policy";
      case 1:
        return "";
      case 2:
        return std::string(Pick(2) ? 70'000 : 300, 'x');
      default:
        return std::string("\xff\xfe\0bad", 6);
    }
  }
  std::vector<double> Doubles(int32_t count) {
    std::vector<double> values(count, 0.1);
    for (double& v : values) {
      if (Pick(4) == 0) v = Double();
    }
    return values;
  }

  arm_state_t State() {
    arm_state_t m;
    m.utime = Pick(2) ? Int64() : 1'700'000'000'000'000 + Pick(1000) * 20'000;
    m.seq = Int64();
    m.num_joints = Count();
    m.joint_names.assign(m.num_joints, Pick(2) ? "j" : Text());
    m.position = Doubles(m.num_joints);
    m.velocity = Doubles(m.num_joints);
    m.effort = Doubles(m.num_joints);
    m.status = static_cast<int8_t>(Pick(2) ? 0 : Int32());
    m.status_detail = Text();
    return m;
  }
  arm_command_t Command() {
    arm_command_t m;
    m.utime = Int64();
    m.seq = Int64();
    m.source = Text();
    m.observation_utime = Int64();
    m.observation_seq = Int64();
    m.num_joints = Count();
    m.position = Doubles(m.num_joints);
    m.auth_size = Pick(3) == 0 ? 32 : 0;
    m.auth.assign(m.auth_size, 0xab);
    return m;
  }
  image_t Image() {
    image_t m;
    m.utime = Int64();
    m.seq = Int64();
    m.camera_name = Pick(2) ? "top" : Text();
    m.frame_index = Int64();
    m.width = Pick(2) ? 64 : Int32();
    m.height = Pick(2) ? 48 : Int32();
    m.row_stride = Pick(2) ? m.width * 3 : Int32();
    m.pixel_format = static_cast<int8_t>(Pick(3) == 0 ? Int32() : Pick(4));
    const int sizes[] = {0, 3, 581, 64 * 48 * 3, 600'000};
    m.data.resize(sizes[Pick(5)]);
    for (auto& byte : m.data) byte = static_cast<uint8_t>(random_());
    if (m.pixel_format == image_t::PIXEL_FORMAT_JPEG && m.data.size() >= 4) {
      m.data[0] = 0xff;  // a JPEG start, so that decoders go past the first check
      m.data[1] = 0xd8;
    }
    m.size = static_cast<int32_t>(m.data.size());
    return m;
  }
  action_chunk_t Chunk() {
    action_chunk_t m;
    m.utime = Int64();
    m.seq = Int64();
    m.observation_utime = Int64();
    m.observation_seq = Int64();
    m.step_period_us = Int64();
    m.num_steps = Pick(2) ? 50 : Count();
    m.num_joints = Count();
    if (static_cast<int64_t>(m.num_steps) * m.num_joints > 200'000) m.num_steps = 1;
    m.actions.assign(m.num_steps, Doubles(m.num_joints));
    return m;
  }
  recorder_control_t RecorderControl() {
    recorder_control_t m;
    m.utime = Int64();
    m.seq = Int64();
    m.command = static_cast<int8_t>(Pick(5));
    m.episode_index = Int32();
    m.task = Text();
    m.duration_s = Double();
    return m;
  }
  sim_control_t SimControl() {
    sim_control_t m;
    m.utime = Int64();
    m.seq = Int64();
    m.command = static_cast<int8_t>(Pick(4));
    m.step_mode = static_cast<int8_t>(Pick(2) ? Pick(3) : Int32());
    m.task = Pick(2) ? "transfer_cube" : Text();
    m.seed = Int64();
    return m;
  }
  sim_task_status_t TaskStatus() {
    sim_task_status_t m{};
    m.utime = Int64();
    m.seq = Int64();
    m.task = Text();
    m.episode_seed = Int64();
    m.tick = Int64();
    m.reward_stage = static_cast<int8_t>(Int32());
    m.max_reward_stage = static_cast<int8_t>(Int32());
    m.stage_name = Text();
    m.success = Pick(2);
    m.step_mode = static_cast<int8_t>(Int32());
    m.held_ticks = Int64();
    return m;
  }
  service_heartbeat_t Heartbeat() {
    service_heartbeat_t m{};
    m.utime = Int64();
    m.seq = Int64();
    // Names of the real services: a spoofed heartbeat must not confuse the checks of others.
    m.service = Pick(2) ? "msact-recorder" : Text();
    m.host = Text();
    m.pid = Int32();
    m.state = static_cast<int8_t>(Int32());
    m.state_detail = Text();
    m.num_metrics = Pick(2) ? 2 : 0;
    m.metric_names.assign(m.num_metrics, Text());
    m.metric_values = Doubles(m.num_metrics);
    return m;
  }

  template <typename Msg>
  Datagram Encode(const std::string& channel, const Msg& message) {
    Datagram datagram{channel, std::vector<uint8_t>(message.getEncodedSize())};
    message.encode(datagram.bytes.data(), 0, static_cast<int>(datagram.bytes.size()));
    return datagram;
  }

  // Cuts, flips or overwrites the encoded bytes: a field's length, the fingerprint, the end.
  void MutateBytes(std::vector<uint8_t>* bytes) {
    if (bytes->empty()) return;
    switch (Pick(4)) {
      case 0:
        bytes->resize(Pick(static_cast<int>(bytes->size())));
        break;
      case 1:
        (*bytes)[Pick(std::min<int>(8, static_cast<int>(bytes->size())))] ^= 0x5a;
        break;
      case 2: {
        const size_t at = Pick(static_cast<int>(bytes->size()));
        const uint8_t word[4] = {0x7f, 0xff, 0xff, 0xff};
        for (size_t i = 0; i < 4 && at + i < bytes->size(); ++i) (*bytes)[at + i] = word[i];
        break;
      }
      default:
        for (int i = 0; i < 8; ++i) (*bytes)[Pick(static_cast<int>(bytes->size()))] = random_();
        break;
    }
  }

  std::mt19937 random_;
};

}  // namespace msact::fuzz
