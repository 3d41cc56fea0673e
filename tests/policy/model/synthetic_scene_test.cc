#include "services/policy/model/synthetic_scene.h"

#include <gtest/gtest.h>

namespace msact::policy {
namespace {

// Learning, not just running: a small MSACT trained for a few hundred CPU steps on the moving-
// disc scene must cut L_rec by at least 5x, and its attention points must follow the disc.
// L_rec is scored on held-out episodes in the inference condition before and after training.
// Measured with this seed: L_rec 0.62 -> 0.11 (5.6x), correlation 0.99.
constexpr int kSteps = 600;
constexpr int kBatch = 8;
constexpr double kMinReconstructionDrop = 5.0;
// Mean of the x and y Pearson correlations of the best point with the disc's true position, on
// held-out episodes.
constexpr double kMinTrackingCorrelation = 0.9;

TEST(SyntheticSceneTest, EpisodesShowTheDiscWhereTheyClaim) {
  SyntheticSceneConfig scene;
  scene.num_episodes = 2;
  const auto episodes = MakeSyntheticEpisodes(scene);
  ASSERT_EQ(episodes.size(), 2u);
  const auto& e = episodes[1];
  EXPECT_EQ(e.frames.sizes(), torch::IntArrayRef({scene.episode_length, 3, 96, 128}));
  for (int t : {0, 17, 59}) {
    const int x = static_cast<int>(std::lround(e.positions[t][0].item<float>() * 127));
    const int y = static_cast<int>(std::lround(e.positions[t][1].item<float>() * 95));
    EXPECT_EQ(e.frames[t][0][y][x].item<uint8_t>(), 230) << "tick " << t;
    EXPECT_EQ(e.frames[t][1][y][x].item<uint8_t>(), 30) << "tick " << t;
  }
  std::mt19937_64 rng(5);
  const ModelConfig c = SmallSyntheticModelConfig(Variant::kMsact, scene);
  const SyntheticBatch batch = SampleSyntheticBatch(episodes, c, 4, &rng);
  EXPECT_EQ(batch.targets.actions.sizes(), torch::IntArrayRef({4, c.chunk_size, 2}));
  EXPECT_EQ(batch.targets.future_frames[0].sizes(),
            torch::IntArrayRef({4, c.chunk_size, 3, 48, 64}));
}

TEST(SyntheticSceneTest, MsactLearnsAndItsPointsFollowTheObject) {
  torch::set_num_threads(2);
  const SyntheticSceneConfig scene;
  const ModelConfig c = SmallSyntheticModelConfig(Variant::kMsact, scene);
  const SyntheticTrainingResult r =
      TrainOnSyntheticScene(c, scene, kSteps, kBatch, kSyntheticSceneRates, 11);
  std::cout << "L_rec " << r.initial_reconstruction << " -> " << r.final_reconstruction
            << ", L_att " << r.final_attention << ", tracking correlation "
            << r.tracking.correlation << " (point " << r.tracking.best_point << ", mean error "
            << r.tracking.mean_error << ")\n";
  EXPECT_GE(r.initial_reconstruction / r.final_reconstruction, kMinReconstructionDrop);
  EXPECT_GE(r.tracking.correlation, kMinTrackingCorrelation);
}

}  // namespace
}  // namespace msact::policy
