#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <torch/torch.h>

#include "services/policy/model/model_config.h"
#include "services/policy/model/msact_model.h"
#include "services/policy/model/train_step.h"

namespace msact::policy {

/// A toy scene for tests and the tracking benchmark: a red disc circles anticlockwise (one turn
/// per episode; start angle and radius 0.2..0.35 differ per episode) over a static textured
/// background with a static green distractor square. Its position therefore determines its
/// future, so one frame suffices to predict the chunk. The "robot" state is uninformative
/// (zeros), so the policy must look; the action at tick t is the disc's position at t + 1, so a
/// chunk is its future trajectory.
/// Deterministic given `seed`. Owns nothing beyond the returned tensors; not thread-safe.
struct SyntheticSceneConfig {
  int height_px = 96;
  int width_px = 128;
  int num_episodes = 8;
  int episode_length = 60;  ///< ticks
  int disc_radius_px = 6;
  uint64_t seed = 1;
};

/// frames (T, 3, H, W) uint8 RGB; positions (T, 2) the disc centre as normalised (x, y) in
/// [0, 1] (the same convention as SoftArgmax2d).
struct SyntheticEpisode {
  torch::Tensor frames;
  torch::Tensor positions;
};

std::vector<SyntheticEpisode> MakeSyntheticEpisodes(const SyntheticSceneConfig& config);

/// A training batch in the model's conventions for a one-camera, num_joints = 2 `model_config`
/// (actions normalised as (p - 0.5) / 0.25). Samples episode and tick uniformly (ACT's
/// random-timestep sampling with chunk padding past the episode end).
struct SyntheticBatch {
  ModelInput input;
  TrainingTargets targets;
};
SyntheticBatch SampleSyntheticBatch(const std::vector<SyntheticEpisode>& episodes,
                                    const ModelConfig& model_config, int batch_size,
                                    std::mt19937_64* rng);

/// How well attention camera 0's points follow the disc over every frame of `episodes` (model in
/// eval mode): for each point the Pearson correlation of its x with the disc's x and of its y
/// with the disc's y; `correlation` is the best point's mean of the two, `mean_error` that
/// point's mean |point - disc| [normalised units].
struct TrackingFigure {
  double correlation = 0;
  double mean_error = 0;
  int best_point = -1;
};
TrackingFigure MeasureTracking(MsactModel& model, const std::vector<SyntheticEpisode>& episodes);

/// A small `variant` model sized for the scene (one camera "top", 2 joints, width 32, K = 8,
/// narrow ResNet18, 48x64 attention input, no dropout) that trains in minutes on a 2-core CPU
/// through the same code paths as the full model.
ModelConfig SmallSyntheticModelConfig(Variant variant, const SyntheticSceneConfig& scene);

/// 100x the paper's rate, to learn in a few hundred steps; the attention modules 10x lower (see
/// LearningRates::attention).
inline constexpr LearningRates kSyntheticSceneRates{1e-3, 1e-3, 1e-4};

/// Result of TrainOnSyntheticScene: L_rec on fixed batches of held-out episodes in the inference
/// condition (eval mode, z = 0) before and after training, the mean L_att of the last 10% of
/// training steps, and the tracking figure on the held-out episodes after training.
struct SyntheticTrainingResult {
  double initial_reconstruction = 0;
  double final_reconstruction = 0;
  double final_attention = 0;
  TrackingFigure tracking;
};

/// Trains a fresh model of `model_config` (one camera, num_joints 2, scene-sized images) on a
/// synthetic scene with AdamW (`lr`, weight decay 1e-4) for `steps` at `batch_size`, seeded.
/// kSyntheticSceneRates are the rates the learning test and the tracking benchmark use.
/// The shared code path of the learning test and `msact-policy bench --tracking`.
SyntheticTrainingResult TrainOnSyntheticScene(const ModelConfig& model_config,
                                              const SyntheticSceneConfig& scene, int steps,
                                              int batch_size, const LearningRates& lr,
                                              uint64_t seed);

}  // namespace msact::policy
