#include "services/policy/train/trainer.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "services/common/episode_io.h"
#include "services/policy/model/checkpoint.h"
#include "services/policy/model/synthetic_scene.h"
#include "services/policy/train/episode_dataset.h"

namespace msact::policy {
namespace {

namespace fs = std::filesystem;

constexpr int kJoints = 3;  // the disc's (x, y) and a constant third joint

// Writes the synthetic scene as ACT-format episodes: qpos = the disc's position now, action =
// its position at t + 1, third joint constant 0.5.
// `edit` (optional) may change episode e's qpos and action at tick t before they are written.
using TickEdit =
    std::function<void(size_t e, int64_t t, std::vector<float>* qpos, std::vector<float>* action)>;
void WriteEpisodes(const fs::path& dir, const std::vector<SyntheticEpisode>& episodes, bool sim,
                   ImageStorage storage, const TickEdit& edit = nullptr) {
  fs::create_directories(dir);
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

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    root_ = fs::temp_directory_path() /
            ("msact_trainer_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    scene_.num_episodes = 5;
    scene_.episode_length = 20;
    episodes_ = MakeSyntheticEpisodes(scene_);
    WriteEpisodes(root_ / "episodes", episodes_, /*sim=*/true, ImageStorage::kRaw);
    model_ = SmallSyntheticModelConfig(Variant::kMsact, scene_);
    model_.num_joints = kJoints;
    model_.chunk_size = 4;
  }
  void TearDown() override { fs::remove_all(root_); }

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

  fs::path root_;
  SyntheticSceneConfig scene_;
  std::vector<SyntheticEpisode> episodes_;
  ModelConfig model_;
};

TEST_F(TrainerTest, DatasetSamplesActChunksWithPaddingAndNormalisation) {
  ModelConfig m = model_;
  const EpisodeDataset dut((root_ / "episodes").string(), m, 0.2, 1);
  EXPECT_EQ(dut.num_episodes(Split::kTrain), 4u);
  EXPECT_EQ(dut.num_episodes(Split::kValidation), 1u);
  EXPECT_EQ(dut.num_ticks(), 100);
  // The third joint is constant: its std is clipped to 0.01 as in ACT.
  EXPECT_FLOAT_EQ(dut.norm_stats().qpos_std[2], 0.01f);
  EXPECT_NEAR(dut.norm_stats().action_mean[2], 0.5f, 1e-6);
  const TrainingBatch a = dut.MakeBatch(Split::kTrain, 16, 3);
  const TrainingBatch b = dut.MakeBatch(Split::kTrain, 16, 3);
  EXPECT_TRUE(torch::equal(a.targets.actions, b.targets.actions)) << "deterministic in the seed";
  EXPECT_EQ(a.input.images[0].sizes(), torch::IntArrayRef({16, 3, 96, 128}));
  EXPECT_EQ(a.targets.future_frames[0].sizes(), torch::IntArrayRef({16, 4, 3, 48, 64}));
  EXPECT_GT(a.targets.is_pad.sum().item<int64_t>(), 0) << "some chunks run past the end";
  // Padded steps hold zeros; the state and first action of a sim episode are the positions at
  // t and t + 1, so de-normalised action 0 is one step ahead of qpos along the circle.
  const torch::Tensor padded = a.targets.actions.masked_select(a.targets.is_pad.unsqueeze(-1));
  EXPECT_EQ(padded.abs().sum().item<float>(), 0.0f);
  const NormStats& s = dut.norm_stats();
  for (int i = 0; i < 16; ++i) {
    const float qx = a.input.qpos[i][0].item<float>() * s.qpos_std[0] + s.qpos_mean[0];
    const float ax = a.targets.actions[i][0][0].item<float>() * s.action_std[0] + s.action_mean[0];
    EXPECT_NEAR(qx, ax, 0.12) << "sample " << i;
  }
}

// Holding the decoded frames in RAM changes where a batch's pixels come from, not what they are.
TEST_F(TrainerTest, CachedAndStreamedFramesGiveTheSameBatches) {
  const EpisodeDataset cached((root_ / "episodes").string(), model_, 0.2, 1, /*budget=*/1e6);
  const EpisodeDataset streamed((root_ / "episodes").string(), model_, 0.2, 1, /*budget=*/0);
  ASSERT_TRUE(cached.frames_cached());
  EXPECT_GT(cached.frame_cache_mb(), 0);
  ASSERT_FALSE(streamed.frames_cached());
  const TrainingBatch a = cached.MakeBatch(Split::kTrain, 8, 5);
  const TrainingBatch b = streamed.MakeBatch(Split::kTrain, 8, 5);
  ASSERT_EQ(a.input.images.size(), b.input.images.size());
  for (size_t c = 0; c < a.input.images.size(); ++c) {
    EXPECT_TRUE(torch::equal(a.input.images[c], b.input.images[c]));
  }
  ASSERT_EQ(a.targets.future_frames.size(), b.targets.future_frames.size());
  for (size_t c = 0; c < a.targets.future_frames.size(); ++c) {
    EXPECT_TRUE(torch::equal(a.targets.future_frames[c], b.targets.future_frames[c]));
  }
}

TEST_F(TrainerTest, TrainsCheckpointsAndResumesOnTheSameTrajectory) {
  const TrainSummary full = Train(SmallRun("full"));
  EXPECT_EQ(full.steps_done, 6);
  for (const char* f :
       {"final/config.json", "final/weights.pt", "final/optimizer.pt",
        "checkpoints/step_00000003/training_state.json", "metrics.csv", "loss_curve.png"}) {
    EXPECT_TRUE(fs::exists(root_ / "full" / f)) << f;
  }
  EXPECT_GE(full.final_validation_loss, 0.0);
  LoadedCheckpoint final =
      LoadCheckpoint((root_ / "full" / "final").string(), torch::kCPU, Variant::kMsact);
  EXPECT_EQ(final.config.image_height_px, 96);
  EXPECT_GT(full.steps_per_s, 0);
  EXPECT_GE(full.data_wait_fraction, 0);
  EXPECT_LE(full.data_wait_fraction, 1);
  EXPECT_GT(full.peak_resident_mb, 10);

  TrainConfig resume = SmallRun("resumed");
  resume.resume_from = (root_ / "full" / "checkpoints" / "step_00000003").string();
  const TrainSummary resumed = Train(resume);
  EXPECT_EQ(resumed.steps_done, 6);
  const std::vector<std::string> a = TrainRows("full"), b = TrainRows("resumed");
  ASSERT_EQ(a.size(), 6u);
  ASSERT_EQ(b.size(), 3u);
  for (size_t i = 0; i < b.size(); ++i) EXPECT_EQ(b[i], a[i + 3]) << "step " << i + 4;

  // The seed alone fixes a run, initial weights included: the same again gives the same losses
  // (LibTorch's own generator has moved on since the first run and differs between processes).
  Train(SmallRun("again"));
  EXPECT_EQ(TrainRows("again"), a);
}

// bf16 autocast trains the same model: finite losses, checkpoints in float32.
TEST_F(TrainerTest, TrainsUnderBfloat16Autocast) {
  TrainConfig c = SmallRun("bf16");
  c.precision = Precision::kBfloat16;
  const TrainSummary summary = Train(c);
  EXPECT_EQ(summary.steps_done, 6);
  EXPECT_TRUE(std::isfinite(summary.final_train_loss));
  LoadedCheckpoint final =
      LoadCheckpoint((root_ / "bf16" / "final").string(), torch::kCPU, Variant::kMsact);
  for (const auto& p : final.model->parameters()) {
    EXPECT_EQ(p.scalar_type(), torch::kFloat32);
  }
}

TEST_F(TrainerTest, RefusesDirectoriesWithoutUsableEpisodes) {
  TrainConfig c = SmallRun("bad");
  c.episode_dir = (root_ / "nothing").string();
  EXPECT_THROW(Train(c), std::exception);
  c = SmallRun("bad");
  c.model.camera_names = {"front"};
  c.model.attention_camera_names = {"front"};
  EXPECT_THROW(Train(c), DatasetError);

  // Non-finite or absurd joint values: refused, naming the file, dataset, tick and joint
  // (they used to train to "loss nan" and a checkpoint of null means, exit 0).
  const std::vector<std::pair<float, std::string>> poisons = {
      {std::numeric_limits<float>::quiet_NaN(), "/observations/qpos holds nan at tick 7"},
      {3e38f, "/action holds 3000000"}};
  for (size_t p = 0; p < poisons.size(); ++p) {
    const fs::path dir = root_ / ("poisoned_" + std::to_string(p));
    WriteEpisodes(dir, episodes_, true, ImageStorage::kRaw,
                  [&](size_t e, int64_t t, std::vector<float>* qpos, std::vector<float>* action) {
                    if (e == 2 && t == 7) (p == 0 ? *qpos : *action)[1] = poisons[p].first;
                  });
    c = SmallRun("bad");
    c.episode_dir = dir.string();
    try {
      Train(c);
      ADD_FAILURE() << "trained on " << poisons[p].first;
    } catch (const DatasetError& error) {
      const std::string what = error.what();
      EXPECT_NE(what.find("episode_2.hdf5"), std::string::npos) << what;
      EXPECT_NE(what.find(poisons[p].second), std::string::npos) << what;
      EXPECT_NE(what.find("joint 1"), std::string::npos) << what;
    }
  }
  // An unfinished episode (a .partial renamed by hand) is refused too.
  const fs::path unfinished = root_ / "unfinished";
  WriteEpisodes(unfinished, episodes_, true, ImageStorage::kRaw);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    EpisodeLayout layout = EpisodeReader((unfinished / "episode_0.hdf5").string()).layout();
    EpisodeWriter writer((unfinished / "episode_9.hdf5").string(), layout, EpisodeMetadata{}, 2);
    const std::vector<float> zeros(kJoints, 0.0f);
    const std::vector<uint8_t> pixels(
        static_cast<size_t>(3 * layout.image_height * layout.image_width), 0);
    for (int t = 0; t < 4; ++t) {
      EpisodeTick tick;
      tick.utime = 1000 + t * 20000;
      tick.qpos = tick.qvel = tick.effort = tick.action = zeros.data();
      tick.frames = {EpisodeFrame{pixels.data(), pixels.size()}};
      writer.Append(tick);
    }
    _exit(0);  // dies without Close(), like a SIGKILL
  }
  waitpid(child, nullptr, 0);
  fs::rename(unfinished / "episode_9.hdf5.partial", unfinished / "episode_9.hdf5");
  c = SmallRun("bad");
  c.episode_dir = unfinished.string();
  try {
    Train(c);
    ADD_FAILURE() << "trained on an unfinished episode";
  } catch (const DatasetError& error) {
    EXPECT_NE(std::string(error.what()).find("episode_9.hdf5 is unfinished"), std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace msact::policy
