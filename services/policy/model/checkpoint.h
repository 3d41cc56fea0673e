#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>

#include <torch/torch.h>

#include "services/policy/model/model_config.h"
#include "services/policy/model/msact_model.h"
#include "services/policy/model/train_step.h"

namespace msact::policy {

/// Thrown when a checkpoint directory or a weights file cannot be used: a file is missing or
/// unreadable, a tensor is missing, unexpected or of the wrong shape, or the checkpoint holds
/// another variant than the caller asked for. what() names the path and the tensor.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Named tensors (parameters and buffers, full dotted names), on the CPU.
using TensorMap = std::map<std::string, torch::Tensor>;

/// Every parameter and buffer of `module`, detached and copied to the CPU.
TensorMap NamedState(torch::nn::Module& module);
/// Writes `tensors` as one pickled {name: tensor} dict (torch.load in Python reads it).
/// @throws CheckpointError.
void SaveTensorFile(const std::string& path, const TensorMap& tensors);
/// Reads a pickled {name: tensor} dict, as written by SaveTensorFile or by Python's torch.save
/// of a state dict (zip format; an OrderedDict is read as a dict). @throws CheckpointError.
TensorMap LoadTensorFile(const std::string& path);
/// Copies `tensors` into `module`'s parameters and buffers (in place, keeping their device).
/// Every module tensor must be present with the same shape, and every tensor of the file must be
/// used, except names for which `ignore(name)` is true. @throws CheckpointError naming the first
/// missing, unexpected or misshaped tensor and `source`.
void AssignState(torch::nn::Module& module, const TensorMap& tensors, const std::string& source,
                 const std::function<bool(const std::string&)>& ignore = nullptr);

/// Loads torchvision's ImageNet ResNet18 weights (the `resnet18-*.pth` torchvision caches, a
/// plain state dict) into `backbone`. The classifier (fc.*) and num_batches_tracked counters are
/// ignored; every other tensor must map onto the backbone and vice versa. Needs a backbone with
/// base_channels 64. @throws CheckpointError.
void LoadResnet18Weights(const std::string& path, ResNet18Backbone& backbone);

/// Where a resumable training run stands. The random state of step s is derived from
/// (seed, s) alone (sampling and dropout are reseeded every step), so step + seed restore it.
struct TrainingState {
  int64_t step = 0;  ///< optimisation steps completed
  uint64_t seed = 0;
  std::string run_json;  ///< the training run's settings, for the record
  /// The metrics row being gathered (steps since the last --log-interval row): the sum of their
  /// losses and their number, so that a run resumed between rows writes the rows an
  /// uninterrupted one writes.
  LossValues pending_log_sum;
  int64_t pending_log_steps = 0;
};

/// A checkpoint directory holds:
///   config.json          {"format": "msact-policy-checkpoint", "format_version": 1,
///                         "model": ModelConfig (variant, cameras, image sizes, ...)}
///   weights.pt           every parameter and buffer ({name: tensor} pickle)
///   norm_stats.json      NormStats of the training data
///   optimizer.pt         optimizer state (only in training checkpoints)
///   training_state.json  TrainingState (only in training checkpoints)
/// Files are written into "<dir>.partial" and renamed to `dir` at the end, so a crash never
/// leaves a half-written checkpoint under the final name (an older `dir` is replaced).
/// @throws CheckpointError.
void SaveCheckpoint(const std::string& dir, MsactModel& model, const NormStats& stats,
                    torch::optim::Optimizer* optimizer = nullptr,
                    const TrainingState* state = nullptr);

/// A checkpoint loaded for inference or further training; model on `device`, in eval mode.
struct LoadedCheckpoint {
  ModelConfig config;
  NormStats stats;
  MsactModel model{nullptr};
};

/// Loads a checkpoint directory. With `expected_variant`, a checkpoint of another variant is
/// refused. @throws CheckpointError naming the directory and what is wrong.
LoadedCheckpoint LoadCheckpoint(const std::string& dir, torch::Device device,
                                std::optional<Variant> expected_variant = std::nullopt);

/// Restores the optimizer state and training state of a training checkpoint into `optimizer`
/// (built over the loaded model's parameters by MakeOptimizer) and returns the state.
/// @throws CheckpointError when the files are missing or do not match the optimizer.
TrainingState LoadTrainingState(const std::string& dir, torch::optim::Optimizer* optimizer);

/// (qpos - mean) / std for (B, J) qpos; and actions * std + mean for (..., J) actions.
torch::Tensor NormaliseQpos(const NormStats& stats, const torch::Tensor& qpos);
torch::Tensor DenormaliseActions(const NormStats& stats, const torch::Tensor& actions);

}  // namespace msact::policy
