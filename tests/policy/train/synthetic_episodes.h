#pragma once
// The synthetic scene (a moving disc) written as ACT-format episodes, and the fixture of the
// trainer's and the dataset's tests: five 20-tick episodes and a small MSACT config for them.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "services/common/episode_io.h"
#include "services/policy/model/synthetic_scene.h"
#include "services/policy/train/trainer.h"

namespace msact::policy {

constexpr int kJoints = 3;  // the disc's (x, y) and a constant third joint

// Writes the synthetic scene as ACT-format episodes: qpos = the disc's position now, action =
// its position at t + 1, third joint constant 0.5.
// `edit` (optional) may change episode e's qpos and action at tick t before they are written.
using TickEdit =
    std::function<void(size_t e, int64_t t, std::vector<float>* qpos, std::vector<float>* action)>;
inline void WriteEpisodes(const std::filesystem::path& dir,
                          const std::vector<SyntheticEpisode>& episodes, bool sim,
                          ImageStorage storage, const TickEdit& edit = nullptr) {
  std::filesystem::create_directories(dir);
  for (size_t e = 0; e < episodes.size(); ++e) {
    const auto& ep = episodes[e];
    EpisodeLayout layout;
    layout.camera_names = {"top"};
    layout.image_height = static_cast<int>(ep.frames.size(2));
    layout.image_width = static_cast<int>(ep.frames.size(3));
    layout.num_joints = kJoints;
    layout.storage = storage;
    EpisodeMetadata metadata;
    metadata.sim = sim;
    EpisodeWriter writer((dir / ("episode_" + std::to_string(e) + ".hdf5")).string(), layout,
                         metadata);
    const int64_t length = ep.frames.size(0);
    for (int64_t t = 0; t < length; ++t) {
      const torch::Tensor hwc = ep.frames[t].permute({1, 2, 0}).contiguous();
      const int64_t next = std::min(t + 1, length - 1);
      std::vector<float> qpos{ep.positions[t][0].item<float>(), ep.positions[t][1].item<float>(),
                              0.5f};
      std::vector<float> action{ep.positions[next][0].item<float>(),
                                ep.positions[next][1].item<float>(), 0.5f};
      if (edit) edit(e, t, &qpos, &action);
      const std::vector<float> zeros(kJoints, 0.0f);
      EpisodeTick tick;
      tick.utime = 1000 + t * 20000;
      tick.qpos = qpos.data();
      tick.qvel = zeros.data();
      tick.effort = zeros.data();
      tick.action = action.data();
      EpisodeFrame frame;
      frame.data = hwc.data_ptr<uint8_t>();
      frame.size = static_cast<size_t>(hwc.numel());
      tick.frames = {frame};
      writer.Append(tick);
    }
    writer.Close();
  }
}

class TrainingDataFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    root_ = std::filesystem::temp_directory_path() /
            ("msact_trainer_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(root_);
    scene_.num_episodes = 5;
    scene_.episode_length = 20;
    episodes_ = MakeSyntheticEpisodes(scene_);
    WriteEpisodes(root_ / "episodes", episodes_, /*sim=*/true, ImageStorage::kRaw);
    model_ = SmallSyntheticModelConfig(Variant::kMsact, scene_);
    model_.num_joints = kJoints;
    model_.chunk_size = 4;
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  TrainConfig SmallRun(const std::string& out) const {
    TrainConfig c;
    c.episode_dir = (root_ / "episodes").string();
    c.output_dir = (root_ / out).string();
    c.model = model_;
    c.model.image_height_px = 0;  // as stored
    c.model.image_width_px = 0;
    c.steps = 6;
    c.batch_size = 2;
    c.lr = 1e-3;
    c.backbone_lr = 1e-3;
    c.attention_lr = 1e-4;
    c.threads = 1;
    c.seed = 9;
    c.validation_interval = 3;
    c.validation_batches = 1;
    c.checkpoint_interval = 3;
    c.log_interval = 1;
    return c;
  }

  std::vector<std::string> TrainRows(const std::string& out) const {
    std::ifstream in(root_ / out / "metrics.csv");
    std::vector<std::string> rows;
    std::string line;
    while (std::getline(in, line)) {
      if (line.find(",train,") != std::string::npos) {
        rows.push_back(line.substr(0, line.rfind(',')));  // without elapsed_s
      }
    }
    return rows;
  }

  std::filesystem::path root_;
  SyntheticSceneConfig scene_;
  std::vector<SyntheticEpisode> episodes_;
  ModelConfig model_;
};

}  // namespace msact::policy
