#pragma once

// Small episode files for the viewer's dataset browser tests (dataset_browser_test and
// viewer_service_test, which serves the same files over HTTP).

#include <cstdint>
#include <filesystem>
#include <vector>

#include "services/common/episode_io.h"

namespace msact::testing {

/// Writes a 3-tick, one-camera ("top", 8x16) raw episode whose frames are uniformly 10, 20, 30,
/// ticks 20 ms apart, the last frame dropped; task transfer_cube, quality_mean_rate_hz 49.5.
/// `layout_change` may alter the layout first (joints, storage, colours).
template <typename LayoutChange>
void WriteEpisode(const std::filesystem::path& path, LayoutChange layout_change) {
  EpisodeLayout layout;
  layout.camera_names = {"top"};
  layout.image_height = 8;
  layout.image_width = 16;
  layout_change(&layout);
  EpisodeMetadata metadata;
  metadata.task = "transfer_cube";
  metadata.numbers["quality_mean_rate_hz"] = 49.5;
  EpisodeWriter writer(path.string(), layout, metadata);
  std::vector<float> joints(layout.num_joints, 0.5f);
  for (int t = 0; t < 3; ++t) {
    std::vector<uint8_t> pixels(16 * 8 * 3, static_cast<uint8_t>(10 * (t + 1)));
    EpisodeTick tick;
    tick.utime = 1'000'000 + 20'000 * t;
    tick.qpos = tick.qvel = tick.effort = tick.action = joints.data();
    EpisodeFrame frame;
    frame.data = pixels.data();
    frame.size = pixels.size();
    frame.capture_utime = tick.utime;
    frame.dropped = t == 2;
    tick.frames = {frame};
    writer.Append(tick);
  }
  writer.Close();
}
inline void WriteEpisode(const std::filesystem::path& path) {
  WriteEpisode(path, [](EpisodeLayout*) {});
}

}  // namespace msact::testing
