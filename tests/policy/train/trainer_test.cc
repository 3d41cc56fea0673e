#include "services/policy/train/trainer.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "services/common/checkpoint_dir.h"
#include "services/common/episode_io.h"
#include "services/policy/model/checkpoint.h"
#include "services/policy/model/synthetic_scene.h"
#include "services/policy/train/episode_dataset.h"
#include "tests/policy/train/synthetic_episodes.h"

namespace msact::policy {
namespace {

namespace fs = std::filesystem;

using TrainerTest = TrainingDataFixture;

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

// A run stopped after a step keeps its steps and the metrics row it was gathering in a
// checkpoint of that step (at 5 inside the second row; at 3 on an interval checkpoint);
// continued from it, it ends as an uninterrupted run.
TEST_F(TrainerTest, AStoppedRunKeepsItsStepsAndContinuesAsIfNeverStopped) {
  auto run = [&](const std::string& out) {
    TrainConfig c = SmallRun(out);
    c.log_interval = 4;  // rows at steps 4 and 6
    return c;
  };
  Train(run("uninterrupted"));
  for (const int stop_after : {5, 3}) {
    const std::string out = "stopped_" + std::to_string(stop_after);
    int steps_seen = -1;  // asked once before the first step too
    const TrainSummary stopped = Train(run(out), [&] { return ++steps_seen == stop_after; });
    EXPECT_TRUE(stopped.stopped);
    EXPECT_EQ(stopped.steps_done, stop_after);
    const fs::path checkpoint = root_ / out / "checkpoints" / CheckpointDirName(stop_after);
    EXPECT_EQ(stopped.final_checkpoint, checkpoint.string());
    EXPECT_TRUE(fs::exists(checkpoint / "training_state.json"));
    EXPECT_FALSE(fs::exists(root_ / out / "final"));

    TrainConfig resume = run(out);
    resume.resume_from = checkpoint.string();
    int asked = 0;
    const TrainSummary resumed = Train(resume, [&] { return ++asked, false; });
    EXPECT_EQ(asked, 6 - stop_after) << "before the first step and after each but the last";
    EXPECT_FALSE(resumed.stopped);
    EXPECT_EQ(resumed.steps_done, 6);
    EXPECT_TRUE(fs::exists(root_ / out / "final" / "config.json"));
    EXPECT_EQ(TrainRows(out), TrainRows("uninterrupted")) << "stopped after " << stop_after;
  }

  // Asked before its first step (Ctrl-C while the episodes load): nothing to keep.
  const TrainSummary unstarted = Train(run("unstarted"), [] { return true; });
  EXPECT_TRUE(unstarted.stopped);
  EXPECT_EQ(unstarted.steps_done, 0);
  EXPECT_TRUE(fs::is_empty(root_ / "unstarted" / "checkpoints"));
  EXPECT_FALSE(fs::exists(root_ / "unstarted" / "final"));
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
