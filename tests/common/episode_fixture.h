#pragma once
// The episode-file fixture of episode_writer_test and episode_reader_test: a small two-camera
// layout, deterministic frames and joints per tick, and a temporary directory.

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "services/common/episode_io.h"
#include "services/common/image.h"
#include "tests/common/test_support.h"

namespace msact {

constexpr int kHeight = 48;
constexpr int kWidth = 64;
constexpr int kJoints = 14;

class EpisodeFileTest : public ::testing::Test {
 protected:
  static EpisodeLayout Layout(ImageStorage storage) {
    EpisodeLayout layout;
    layout.camera_names = {"top", "front"};
    layout.image_height = kHeight;
    layout.image_width = kWidth;
    layout.num_joints = kJoints;
    layout.storage = storage;
    layout.jpeg_quality = 95;
    return layout;
  }

  // Deterministic content per tick and camera: smooth, so JPEG error is small.
  static Image Frame(int tick, int camera) {
    Image image(kWidth, kHeight, PixelFormat::kRgb8);
    for (int y = 0; y < kHeight; ++y) {
      for (int x = 0; x < kWidth; ++x) {
        uint8_t* p = &image.data[(y * kWidth + x) * 3];
        p[0] = static_cast<uint8_t>((x * 4 + tick) % 256);
        p[1] = static_cast<uint8_t>((y * 5 + camera * 60) % 256);
        p[2] = static_cast<uint8_t>(tick % 256);
      }
    }
    return image;
  }

  static std::vector<float> Joints(int tick, float offset) {
    std::vector<float> values(kJoints);
    for (int j = 0; j < kJoints; ++j) values[j] = offset + 0.01f * tick + 0.1f * j;
    return values;
  }

  // Writes ticks [0, ticks) and returns the writer (not closed).
  static void AppendTicks(EpisodeWriter* writer, int first, int ticks) {
    for (int t = first; t < first + ticks; ++t) {
      const std::vector<float> qpos = Joints(t, 0), qvel = Joints(t, 1), effort = Joints(t, 2),
                               action = Joints(t, 3);
      const Image top = Frame(t, 0), front = Frame(t, 1);
      EpisodeTick tick;
      tick.utime = 1'000'000 + t * 20'000;
      tick.qpos = qpos.data();
      tick.qvel = qvel.data();
      tick.effort = effort.data();
      tick.action = action.data();
      tick.frames.push_back({top.data.data(), top.data.size(), false, tick.utime - 3000, false});
      tick.frames.push_back(
          {front.data.data(), front.data.size(), false, tick.utime - 4000, t % 7 == 0});
      writer->Append(tick);
    }
  }

  // A closed episode of ticks [0, ticks) at `path`.
  static void WriteEpisode(const std::string& path, ImageStorage storage, int ticks) {
    EpisodeWriter writer(path, Layout(storage), EpisodeMetadata{});
    AppendTicks(&writer, 0, ticks);
    writer.Close();
  }

  std::string Path(const std::string& name) const { return dir_ / name; }

  testing::ScopedTempDir dir_{"msact_episode_file"};
};

inline double MeanAbsError(const Image& a, const Image& b) {
  double sum = 0;
  for (size_t i = 0; i < a.data.size(); ++i) sum += std::abs(a.data[i] - b.data[i]);
  return sum / a.data.size();
}

}  // namespace msact
