#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "services/policy/train/trainer.h"

namespace msact::policy {

/// Flags of `msact-policy train`, parsed into a TrainConfig by RunTrainCommand.
struct TrainFlags {
  TrainConfig config;
  std::string model_config_json;  ///< a ModelConfig JSON file as the base of the model settings
  // Without the flag: the --model-config file's, else ModelConfig's defaults (msact, "top").
  std::optional<std::string> variant;
  std::optional<std::string> cameras;  ///< comma-separated, in input order
  /// Without the flag: the file's where it names them (and, for sa and msact, some) and
  /// --cameras is not given, else DefaultAttentionCameras.
  std::optional<std::string> attention_cameras;
  std::string image;  ///< "HxW"; empty: as stored (a file's image size is not used)
  // Model settings given as flags: they win over the file's (they are what the command line
  // asks for, e.g. the experiment's msact_no_latt variant passes --attention-loss-weight 0).
  std::optional<int> chunk_size;
  std::optional<double> kl_weight;
  std::optional<double> attention_loss_weight;
  std::optional<int> attention_target_stride;
  bool recompute_attention_targets = false;  ///< turns it on over the file's setting
  std::string precision = "fp32";
  std::string log_level = "info";
};
CLI::App* AddTrainCommand(CLI::App& app, TrainFlags* flags);
/// The TrainConfig the flags ask for: the --model-config file (else the defaults), then every
/// model setting given as a flag. @throws PolicyConfigError.
TrainConfig ResolveTrainConfig(const TrainFlags& flags);
/// Runs Train on ResolveTrainConfig(flags), returns the exit code: kExitOk, or kExitStopped when
/// SIGINT/SIGTERM ended it after a step, with a checkpoint of that step to --resume from.
/// Configuration errors throw PolicyConfigError; data/checkpoint errors their own exceptions.
int RunTrainCommand(const TrainFlags& flags);

}  // namespace msact::policy
