#include "services/policy/train/episode_dataset.h"

#include <gtest/gtest.h>

#include "tests/policy/train/synthetic_episodes.h"

namespace msact::policy {
namespace {

using EpisodeDatasetTest = TrainingDataFixture;

TEST_F(EpisodeDatasetTest, DatasetSamplesActChunksWithPaddingAndNormalisation) {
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
TEST_F(EpisodeDatasetTest, CachedAndStreamedFramesGiveTheSameBatches) {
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

}  // namespace
}  // namespace msact::policy
