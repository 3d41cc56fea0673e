#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "services/policy/train/trainer.h"

namespace msact::policy {

/// Flags of `msact-policy train`, parsed into a TrainConfig by RunTrainCommand.
struct TrainFlags {
  TrainConfig config;
  std::string variant = "msact";
  std::string cameras = "top";
  std::string attention_cameras;  ///< empty: DefaultAttentionCameras
  std::string image;              ///< "HxW" override; empty: as stored
  std::string model_config_json;  ///< a ModelConfig JSON file as the base of the model settings
  std::string precision = "fp32";
  std::string log_level = "info";
};
CLI::App* AddTrainCommand(CLI::App& app, TrainFlags* flags);
/// Builds the TrainConfig, runs Train, returns the exit code (0 on success). Configuration
/// errors throw PolicyConfigError; data/checkpoint errors their own exceptions.
int RunTrainCommand(const TrainFlags& flags);

}  // namespace msact::policy
