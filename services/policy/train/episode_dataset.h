#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <torch/torch.h>

#include "services/policy/model/model_config.h"
#include "services/policy/model/msact_model.h"

namespace msact {
class EpisodeReader;
}

namespace msact::policy {

/// Thrown when the episode directory cannot be used for training: no episodes, a camera missing
/// from a file, joint counts that disagree with the model. what() names the file.
class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One training or validation batch, on the CPU, in MsactModel's conventions.
struct TrainingBatch {
  ModelInput input;
  TrainingTargets targets;
};

enum class Split { kTrain, kValidation };

/// The ACT-format episodes (`episode_*.hdf5`) of a directory, prepared for training `model`:
/// - qpos and action of every tick in memory, and their NormStats (ACT: mean and std over all
///   ticks of all episodes, std clipped below at 0.01);
/// - every frame of every attention camera decoded once at start-up, resized to the model's
///   resolution and then to the attention resolution (the same functions as the model's own
///   path), kept as uint8 [ticks x 3 x h x w] per episode (120x160: 57.6 kB a frame), so the K
///   future frames of L_att cost a copy, not K decodes;
/// - the frames of every camera at the model's resolution decoded once and held in RAM (uint8)
///   when they fit `frame_cache_budget_mb`, so a batch is a copy; otherwise (the log says so)
///   read and decoded from the files for each sample that needs them.
/// Episodes are split into train / validation by a seeded shuffle (ACT: 80/20; at least one
/// training episode; none for validation when there is a single episode).
///
/// MakeBatch may be called from several threads at once: every HDF5 call is serialised by one
/// mutex (the HDF5 library is a serial build), JPEG decoding and resizing run outside it.
/// Construction @throws DatasetError (or EpisodeFormatError from the reader).
class EpisodeDataset {
 public:
  /// `frame_cache_budget_mb` [MiB]: the most the decoded frame cache may take; negative: half
  /// of the memory the system has available now (MemAvailable); 0: no cache.
  EpisodeDataset(const std::string& episode_dir, const ModelConfig& model,
                 double validation_fraction, uint64_t split_seed,
                 double frame_cache_budget_mb = -1);
  ~EpisodeDataset();
  EpisodeDataset(const EpisodeDataset&) = delete;
  EpisodeDataset& operator=(const EpisodeDataset&) = delete;

  const NormStats& norm_stats() const { return stats_; }
  /// Normalises with `stats` instead of the data's own (a resumed run keeps its checkpoint's).
  /// Call before any MakeBatch. @throws DatasetError when the lengths do not match.
  void UseNormStats(const NormStats& stats);
  size_t num_episodes(Split split) const;
  int64_t num_ticks() const;  ///< over all episodes
  /// (stored height, width) of the episodes' frames [px].
  std::pair<int, int> stored_image_size() const { return stored_size_; }
  /// Whether every camera's frames are held decoded in RAM, and their size [MiB].
  bool frames_cached() const { return frames_cached_; }
  double frame_cache_mb() const { return frame_cache_mb_; }

  /// ACT's sampling: `batch_size` (episode, tick) pairs drawn uniformly from `split` by a
  /// generator seeded with `sample_seed`; the chunk starts at the tick (sim episodes) or one tick
  /// earlier (real episodes, ACT's alignment "hack"), zero-padded with is_pad past the end.
  /// Deterministic in its arguments. @throws DatasetError for an empty split.
  TrainingBatch MakeBatch(Split split, int batch_size, uint64_t sample_seed) const;

 private:
  struct Episode;
  int AttentionIndex(const std::string& camera) const;  // -1: no attention module
  torch::Tensor ReadModelFrame(const Episode& episode, const std::string& camera,
                               int64_t tick) const;

  ModelConfig model_;
  std::vector<std::unique_ptr<Episode>> episodes_;
  std::vector<size_t> train_, validation_;
  NormStats stats_;
  std::pair<int, int> stored_size_{0, 0};
  bool frames_cached_ = false;
  double frame_cache_mb_ = 0;
  mutable std::mutex hdf5_mutex_;
};

/// Builds the batches of steps first_step, first_step + 1, ... in `num_threads` background
/// threads, at most `queue_depth` ahead of the consumer, so that data loading overlaps the
/// model's step. The batch of step s is MakeBatch(kTrain, batch_size, StepSeed(seed, s)): the
/// same whatever the thread timing, so a resumed run sees the same batches. Threads start in
/// the constructor and are joined by the destructor. Next() is for one consumer thread; a
/// worker's exception is rethrown by Next().
class BatchPrefetcher {
 public:
  BatchPrefetcher(const EpisodeDataset* dataset, int batch_size, uint64_t seed, int64_t first_step,
                  int num_threads, int queue_depth);
  ~BatchPrefetcher();
  BatchPrefetcher(const BatchPrefetcher&) = delete;
  BatchPrefetcher& operator=(const BatchPrefetcher&) = delete;

  /// Blocks until the next step's batch is ready.
  TrainingBatch Next();

 private:
  void Work();

  const EpisodeDataset* dataset_;  // borrowed, outlives this
  int batch_size_;
  uint64_t seed_;
  int queue_depth_;
  std::mutex mutex_;
  std::condition_variable changed_;
  int64_t next_to_build_;
  int64_t next_to_take_;
  bool stopping_ = false;
  std::exception_ptr error_;
  std::map<int64_t, TrainingBatch> ready_;
  std::vector<std::thread> threads_;
};

/// A well-mixed 64-bit seed for (seed, step) (splitmix64).
uint64_t StepSeed(uint64_t seed, int64_t step);

}  // namespace msact::policy
