#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "services/common/service_options.h"

namespace msact::policy {

/// Flags of `msact-policy serve`.
struct ServeFlags {
  CommonOptions common;
  std::string checkpoint;
  std::string device = "cpu";
  int threads = 2;
  std::string precision = "fp32";  ///< autocast of the forward pass (fp32 | bf16 | fp16)
  std::string answer = "auto";
  int64_t max_frame_age_us = 100'000;
  double ensemble_k = 0.01;
};
CLI::App* AddServeCommand(CLI::App& app, ServeFlags* flags);
/// Loads the checkpoint and runs the service until SIGINT/SIGTERM.
int RunServeCommand(const ServeFlags& flags);

/// Flags of `msact-policy viz`.
struct VizFlags {
  CommonOptions common;
  std::string camera = "top";
  std::string out_dir = "attention";
  int frames = 100;
  double timeout_s = 60;
};
CLI::App* AddVizCommand(CLI::App& app, VizFlags* flags);
int RunVizCommand(const VizFlags& flags);

/// Flags of `msact-policy bench-e2e`: the service's end-to-end latency (last input arrival ->
/// ALOHA_COMMAND published) and its stages, on in-process LCM, with freshly initialised
/// checkpoints of `variant` and ACT timed in the same run.
struct EndToEndBenchFlags {
  std::string variant = "msact";
  int cameras = 1;
  std::string image = "480x640";
  std::string device = "cpu";
  int threads = 2;
  std::string precision = "fp32";
  int iterations = 10;
  int warmup = 2;
};
CLI::App* AddEndToEndBenchCommand(CLI::App& app, EndToEndBenchFlags* flags);
int RunEndToEndBenchCommand(const EndToEndBenchFlags& flags);

}  // namespace msact::policy
