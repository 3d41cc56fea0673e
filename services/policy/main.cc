// msact-policy: the policy service's executable. Subcommands:
//   bench  times the model (LibTorch only)               -> services/policy/model/benchmark.h
//   train  trains on ACT-format episodes (needs services) -> services/policy/train/train_command.h
//   serve, viz, bench-e2e: the LCM service (needs services) ->
//   services/policy/runtime/serve_command.h
#include <chrono>
#include <exception>
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#ifdef MSACT_POLICY_HAS_BUILD_INFO
#include "services/common/build_info.h"
#endif
#include "services/common/exit_codes.h"
#include "services/common/image_size.h"
#include "services/policy/model/benchmark.h"
#include "services/policy/model/host_memory.h"
#include "services/policy/model/model_config.h"
#ifdef MSACT_POLICY_HAS_TRAIN
#include "services/policy/train/episode_dataset.h"
#include "services/policy/train/train_command.h"
#endif
#ifdef MSACT_POLICY_HAS_SERVE
#include "services/policy/runtime/serve_command.h"
#endif

namespace msact::policy {
namespace {

// --image "HxW" -> height, width [px].
void ParseImageFlag(const std::string& text, int* height_px, int* width_px) {
  try {
    ParseImageSize(text, height_px, width_px);
  } catch (const std::invalid_argument& error) {
    throw PolicyConfigError(error.what());
  }
}

struct BenchFlags {
  BenchOptions options;
  std::string variant = "msact";
  std::string image = "480x640";
  std::string precision = "fp32";
  std::string episodes;  // a dataset to time batch assembly on
};

CLI::App* AddBenchCommand(CLI::App& app, BenchFlags* flags) {
  CLI::App* cmd = app.add_subcommand("bench",
                                     "Time forward passes and a training step, and "
                                     "report the variant's cost relative to ACT");
  BenchOptions& o = flags->options;
  cmd->add_option("--variant", flags->variant, "act | sa | msact (ACT is always timed too)");
  cmd->add_option("--cameras", o.num_cameras, "number of cameras, 1..4");
  cmd->add_option("--image", flags->image, "full-resolution image size HxW [px]");
  cmd->add_option("--device", o.device, "cpu | cuda | cuda:N");
  cmd->add_option("--threads", o.threads, "torch intra-op threads (Debian's default is 1)");
  cmd->add_option("--warmup", o.warmup_iterations, "untimed forward passes first");
  cmd->add_option("--iterations", o.iterations, "timed forward passes (p50/p99 over these)");
  cmd->add_option("--batch", o.train_batch_size, "batch size of the timed training step");
  cmd->add_option("--train-iterations", o.train_iterations, "timed training steps (0: none)");
  cmd->add_option("--precision", flags->precision,
                  "fp32 | bf16 | fp16 (fp16: CUDA only): autocast of matrix products and "
                  "convolutions");
  cmd->add_option("--model-config", o.model_config_json,
                  "ModelConfig JSON whose sizes replace the paper's (e.g. a protocol's model)");
#ifdef MSACT_POLICY_HAS_TRAIN
  cmd->add_option("--episodes", flags->episodes,
                  "also time the assembly of training batches from this episode directory");
#endif
  cmd->add_flag("--tracking", o.tracking,
                "instead, train a small model on a synthetic scene with and without L_att and "
                "report how well its attention points follow the moving object");
  cmd->add_option("--tracking-steps", o.tracking_steps, "training steps of --tracking");
  return cmd;
}

int DoMain(int argc, char** argv) {
  CLI::App app{"msact-policy: MSACT model, training and benchmark"};
  app.require_subcommand(1);
#ifdef MSACT_POLICY_HAS_BUILD_INFO
  // What a record of results names (msact-experiment asks each child it runs).
  app.set_version_flag("--version", std::string(BuildCommit()),
                       "print the commit this binary was built from and exit");
#endif
  BenchFlags bench;
  CLI::App* bench_cmd = AddBenchCommand(app, &bench);
#ifdef MSACT_POLICY_HAS_TRAIN
  TrainFlags train;
  CLI::App* train_cmd = AddTrainCommand(app, &train);
#endif
#ifdef MSACT_POLICY_HAS_SERVE
  ServeFlags serve;
  CLI::App* serve_cmd = AddServeCommand(app, &serve);
  VizFlags viz;
  CLI::App* viz_cmd = AddVizCommand(app, &viz);
  EndToEndBenchFlags bench_e2e;
  CLI::App* bench_e2e_cmd = AddEndToEndBenchCommand(app, &bench_e2e);
#endif
  if (const auto status = ParseFlags(&app, argc, argv)) return *status;
  try {
    if (bench_cmd->parsed()) {
      bench.options.variant = ParseVariant(bench.variant);
      ParseImageFlag(bench.image, &bench.options.image_height_px, &bench.options.image_width_px);
      bench.options.precision = ParsePrecision(bench.precision);
#ifdef MSACT_POLICY_HAS_TRAIN
      std::unique_ptr<EpisodeDataset> dataset;
      if (!bench.episodes.empty()) {
        dataset = std::make_unique<EpisodeDataset>(
            bench.episodes, BenchModelConfig(bench.options.variant, bench.options), 0.0, 0);
        bench.options.time_batch_ms = [&, step = int64_t{0}]() mutable {
          const auto start = std::chrono::steady_clock::now();
          dataset->MakeBatch(Split::kTrain, bench.options.train_batch_size, StepSeed(1, step++));
          return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
        };
      }
#endif
      return RunBench(bench.options, std::cout);
    }
#ifdef MSACT_POLICY_HAS_SERVE
    if (serve_cmd->parsed()) return RunServeCommand(serve);
    if (viz_cmd->parsed()) return RunVizCommand(viz);
    if (bench_e2e_cmd->parsed()) return RunEndToEndBenchCommand(bench_e2e);
#endif
#ifdef MSACT_POLICY_HAS_TRAIN
    if (train_cmd->parsed()) return RunTrainCommand(train);
#endif
  } catch (const PolicyConfigError& e) {
    std::cerr << "msact-policy: " << e.what() << "\n";
    return kExitConfigError;
  } catch (const std::exception& e) {
    std::cerr << "msact-policy: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitFailure;
}

}  // namespace
}  // namespace msact::policy

int main(int argc, char** argv) {
  msact::policy::KeepLargeHostBuffersForReuse();
  return msact::policy::DoMain(argc, argv);
}
