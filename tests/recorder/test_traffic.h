#pragma once
// Deterministic ALOHA traffic for the recorder tests and the test publisher: the content of
// tick k is a pure function of k, so a test can recompute what was published at any tick.

#include <cstdint>
#include <string>
#include <vector>

#include "msact/arm_command_t.hpp"
#include "msact/arm_state_t.hpp"
#include "msact/image_t.hpp"
#include "services/common/image_codec.h"
#include "services/common/robot_spec.h"
#include "tests/common/test_messages.h"

namespace msact {
namespace test_traffic {

constexpr int64_t kPeriodUs = 20'000;
constexpr int kJpegQuality = 90;

/// [rad] joint j of state k; the tick index is recoverable from qpos[0] (see TickOf).
inline double StatePosition(int64_t k, int j) { return 0.001 * k + 0.01 * j; }
inline double CommandPosition(int64_t k, int j) { return 0.5 + 0.001 * k - 0.01 * j; }
/// Tick index of a recorded qpos row.
inline int64_t TickOf(float qpos0) { return static_cast<int64_t>(qpos0 / 0.001 + 0.5); }

inline arm_state_t State(int64_t k, int64_t utime) {
  arm_state_t state;
  state.utime = utime;
  state.seq = k;
  state.num_joints = aloha::kNumJoints;
  state.joint_names.assign(aloha::JointNames().begin(), aloha::JointNames().end());
  for (int j = 0; j < aloha::kNumJoints; ++j) {
    state.position.push_back(StatePosition(k, j));
    state.velocity.push_back(-StatePosition(k, j));
    state.effort.push_back(2 * StatePosition(k, j));
  }
  state.status = arm_state_t::STATUS_OK;
  return state;
}

inline arm_command_t Command(int64_t k, int64_t observation_utime) {
  arm_command_t command;
  command.utime = observation_utime + 1000;
  command.seq = k;
  command.source = "test";
  command.observation_utime = observation_utime;
  command.observation_seq = k;
  command.num_joints = aloha::kNumJoints;
  for (int j = 0; j < aloha::kNumJoints; ++j) command.position.push_back(CommandPosition(k, j));
  command.auth_size = 0;
  return command;
}

/// Packed RGB8 pixels of camera `camera` at tick k: smooth (so JPEG stays close) and distinct.
inline std::vector<uint8_t> Pixels(int64_t k, int camera, int width, int height) {
  std::vector<uint8_t> data(static_cast<size_t>(width) * height * 3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      uint8_t* p = &data[(static_cast<size_t>(y) * width + x) * 3];
      p[0] = static_cast<uint8_t>((x * 4 + k * 3) % 256);
      p[1] = static_cast<uint8_t>((y * 4 + camera * 70) % 256);
      p[2] = static_cast<uint8_t>((k * 7 + camera * 30) % 256);
    }
  }
  return data;
}

/// The JPEG of Pixels(k, camera) as the publisher sends it.
inline std::vector<uint8_t> JpegPixels(ImageCodec* codec, int64_t k, int camera, int width,
                                       int height) {
  const std::vector<uint8_t> raw = Pixels(k, camera, width, height);
  return codec->EncodeJpeg(ImageView{width, height, PixelFormat::kRgb8, width * 3, raw.data()},
                           kJpegQuality);
}

inline image_t Frame(ImageCodec* codec, int64_t k, int camera, const std::string& name, int width,
                     int height, bool jpeg, int64_t capture_utime) {
  image_t image = testing::RgbFrame(name, width, height, capture_utime, k);
  if (jpeg) {
    image.data = JpegPixels(codec, k, camera, width, height);
    image.pixel_format = image_t::PIXEL_FORMAT_JPEG;
    image.row_stride = 0;
  } else {
    image.data = Pixels(k, camera, width, height);
  }
  image.size = static_cast<int32_t>(image.data.size());
  return image;
}

/// FNV-1a of a byte string, for comparing frames.
inline uint64_t Checksum(const std::vector<uint8_t>& bytes) {
  uint64_t hash = 1469598103934665603ULL;
  for (uint8_t b : bytes) hash = (hash ^ b) * 1099511628211ULL;
  return hash;
}

}  // namespace test_traffic
}  // namespace msact
