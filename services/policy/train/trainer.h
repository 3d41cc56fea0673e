#pragma once

#include <cstdint>
#include <string>

#include "services/common/stop_predicate.h"
#include "services/policy/model/model_config.h"
#include "services/policy/model/precision.h"

namespace msact::policy {

/// One training run of `msact-policy train`. Defaults are the paper's (AdamW, lr 1e-5, weight
/// decay 1e-4, batch 8, 100K steps). Intervals are in optimisation steps.
struct TrainConfig {
  std::string episode_dir;  ///< directory of ACT-format episode_*.hdf5 files
  std::string output_dir;   ///< checkpoints/, final/, metrics.csv, loss_curve.png go here
  /// Variant, cameras, attention cameras and every model setting. image_height_px/width_px of
  /// 0 mean "as stored in the episodes"; other values resize every frame (small machines).
  ModelConfig model;
  int64_t steps = 100000;
  int batch_size = 8;
  double lr = 1e-5;
  double backbone_lr = 1e-5;   ///< ACT trains layer2..4 of the ResNet18 at this rate
  double attention_lr = 1e-5;  ///< the attention-point modules (see LearningRates::attention)
  double weight_decay = 1e-4;
  uint64_t seed = 0;
  std::string device = "cpu";  ///< "cpu", "cuda", "cuda:N"
  int threads = 2;             ///< torch intra-op threads
  int loader_threads = 2;      ///< background batch builders
  int prefetch_depth = 4;      ///< batches built ahead of the model
  /// [MiB] most the decoded frames held in RAM may take; negative: half the available memory.
  double frame_cache_mb = -1;
  /// Autocast of the forward passes (training and validation); weights, optimizer and losses
  /// stay float32. bf16 needs AVX-512 BF16 (or AMX) on a CPU to be faster.
  Precision precision = Precision::kFloat32;
  double validation_fraction = 0.2;
  int64_t validation_interval = 1000;
  int validation_batches = 4;
  int64_t checkpoint_interval = 10000;
  int64_t log_interval = 10;  ///< metrics.csv gets the mean training losses every this many steps
  /// torchvision resnet18-*.pth; empty: random backbone (the log warns).
  std::string resnet18_weights;
  /// A training checkpoint directory to continue from; its model config, normalisation and
  /// seed win over the flags; `steps` is the total to reach.
  std::string resume_from;
};

/// Where a finished run ended.
struct TrainSummary {
  int64_t steps_done = 0;
  double final_train_loss = 0;        ///< mean total loss of the last log interval
  double final_validation_loss = -1;  ///< total (L_rec + L_att, z = 0) of the last validation
  /// final/, or when `stopped` checkpoints/step_<steps_done>, a training checkpoint to resume
  /// (resume_from, possibly empty, when it stopped before its first step).
  std::string final_checkpoint;
  bool stopped = false;           ///< should_stop ended the run before config.steps
  double steps_per_s = 0;         ///< optimisation steps per second of this call's steps
  double data_wait_fraction = 0;  ///< share of step time spent waiting for a batch
  double peak_resident_mb = 0;    ///< [MiB] the process's peak resident memory (VmHWM)
};

/// Trains, writing to config.output_dir:
///   checkpoints/step_<N>/  every checkpoint_interval steps (training checkpoints)
///   final/                 at the end (a training checkpoint; load it for serving too)
///   metrics.csv            step,split,total,reconstruction,kl,attention,elapsed_s
///   loss_curve.png         training and validation losses over steps (log scale)
/// A progress bar with steps/s, ETA, the loss, the share of time spent waiting for batches and
/// the process's peak memory goes to stderr; messages go to the spdlog logger.
/// Validation runs in eval mode with z = 0 (the inference condition), on fixed batches of the
/// validation episodes. Randomness of step s (batch sampling, dropout, CVAE noise) is derived
/// from (seed, s), so a resumed run repeats an uninterrupted one step for step.
/// `should_stop` is asked before the first step and after every step but the last: true ends
/// the run there, keeping the steps done as checkpoints/step_<N> (with the metrics row being
/// gathered), from which resume_from continues exactly as if never stopped; no final/ is
/// written.
/// Blocks the calling thread; starts loader threads for the duration of the call.
/// @throws PolicyConfigError, DatasetError, CheckpointError, EpisodeFormatError.
TrainSummary Train(const TrainConfig& config, const StopPredicate& should_stop = {});

}  // namespace msact::policy
