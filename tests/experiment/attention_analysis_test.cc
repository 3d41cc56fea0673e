#include "services/experiment/attention_analysis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace msact::experiment {
namespace {

// 160x120: the "on an entity" radius is 0.05 * 200 = 10 px. Two points: the first starts on
// the object and moves 3 px right per traced tick; the second stays put, 22.4 px from the
// object and 50 px from the gripper at the origin.
const char* kTrace = R"({
  "camera": "top", "width": 160, "height": 120,
  "modality_names": ["latent", "joints", "points", "camera"],
  "ticks": [
    {"tick": 0, "stage": 0, "objects_px": [[50, 50]], "grippers_px": [[0, 0], [-1, -1]],
     "points_px": [[50, 50], [30, 40]], "intensity": [0.1, 0.2, 0.01, 0.005]},
    {"tick": 1, "stage": 1, "objects_px": [[50, 50]], "grippers_px": [[0, 0], [-1, -1]],
     "points_px": [[53, 50], [30, 40]], "intensity": [0.3, 0.2, 0.03, 0.001]},
    {"tick": 2, "stage": 1, "objects_px": [[50, 50]], "grippers_px": [[0, 0], [-1, -1]]},
    {"tick": 3, "stage": 1, "objects_px": [[50, 50]], "grippers_px": [[0, 0], [-1, -1]],
     "points_px": [[56, 50], [30, 40]], "intensity": [0.2, 0.2, 0.02, 0.003]}
  ]})";

TEST(AttentionAnalysisTest, DriftOnAConstructedEpisode) {
  EXPECT_DOUBLE_EQ(OnEntityRadiusPx(160, 120), 10.0);
  const DriftFigures f = DriftOfTrace(kTrace);
  EXPECT_EQ(f.ticks, 3);
  // Jitter over consecutive ticks with points only (tick 2 has none): 3 px and 0 px, once.
  EXPECT_DOUBLE_EQ(f.jitter_px, 1.5);
  // Nearest: point 1 at 0, 3, 6 px from the object; point 2 at 50 px from the gripper at the
  // origin and 22.36 px from the object; the gripper behind the camera (-1) does not count.
  const double far = std::hypot(20.0, 10.0);
  EXPECT_NEAR(f.nearest_entity_px, (0 + 3 + 6 + 3 * far) / 6, 1e-9);
  EXPECT_DOUBLE_EQ(f.on_entity_fraction, 3.0 / 6);
  EXPECT_THROW(DriftOfTrace("{}"), std::runtime_error);
}

TEST(AttentionAnalysisTest, IntensityPerModalityAndStage) {
  const IntensityFigures f = IntensityOfTrace(kTrace);
  ASSERT_EQ(f.modalities.size(), 4u);
  EXPECT_EQ(f.ticks, (std::vector<int>{0, 1, 3}));
  EXPECT_EQ(f.stages, (std::vector<int>{0, 1, 1}));
  EXPECT_NEAR(f.mean[0], 0.2, 1e-12);
  EXPECT_NEAR(f.mean[2], 0.02, 1e-12);
  EXPECT_NEAR(f.mean_by_stage.at(0)[0], 0.1, 1e-12);
  EXPECT_NEAR(f.mean_by_stage.at(1)[0], 0.25, 1e-12);
  EXPECT_NEAR(f.mean_by_stage.at(1)[3], 0.002, 1e-12);
}

TEST(AttentionAnalysisTest, MeanSkipsEpisodesWithoutPoints) {
  DriftFigures a, b, none;
  a.ticks = 10;
  a.jitter_px = 2;
  b.ticks = 20;
  b.jitter_px = 4;
  const DriftFigures mean = MeanDrift({a, none, b});
  EXPECT_EQ(mean.ticks, 30);
  EXPECT_DOUBLE_EQ(mean.jitter_px, 3);
}

}  // namespace
}  // namespace msact::experiment
