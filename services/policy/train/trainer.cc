#include "services/policy/train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include "services/common/checkpoint_dir.h"
#include "services/common/episode_io.h"
#include "services/common/progress.h"
#include "services/policy/model/checkpoint.h"
#include "services/policy/model/host_memory.h"
#include "services/policy/model/msact_model.h"
#include "services/policy/model/train_step.h"
#include "services/policy/train/episode_dataset.h"
#include "services/policy/train/training_log.h"

namespace msact::policy {
namespace {

namespace fs = std::filesystem;

constexpr uint64_t kValidationSalt = 0x5eed5a17ULL;
constexpr uint64_t kTorchSeedSalt = 0x70c4ULL;

TrainingBatch ToDevice(const TrainingBatch& batch, const torch::Device& device) {
  if (device.is_cpu()) return batch;
  TrainingBatch out;
  out.input.qpos = batch.input.qpos.to(device);
  for (const auto& image : batch.input.images) out.input.images.push_back(image.to(device));
  out.targets.actions = batch.targets.actions.to(device);
  out.targets.is_pad = batch.targets.is_pad.to(device);
  for (const auto& f : batch.targets.future_frames)
    out.targets.future_frames.push_back(f.to(device));
  return out;
}

std::string RunJson(const TrainConfig& c) {
  std::ostringstream s;
  s << "{\"episode_dir\": \"" << c.episode_dir << "\", \"steps\": " << c.steps
    << ", \"batch_size\": " << c.batch_size << ", \"lr\": " << c.lr
    << ", \"backbone_lr\": " << c.backbone_lr << ", \"attention_lr\": " << c.attention_lr
    << ", \"weight_decay\": " << c.weight_decay << ", \"precision\": \"" << ToString(c.precision)
    << "\", \"resnet18_weights\": \"" << c.resnet18_weights << "\"}";
  return s.str();
}

LossValues Validate(MsactModel& model, const std::vector<TrainingBatch>& batches,
                    const torch::Device& device, Precision precision) {
  LossValues sum;
  model->eval();
  {
    torch::NoGradGuard no_grad;
    const AutocastScope autocast(precision, device);
    for (const auto& cpu_batch : batches) {
      const TrainingBatch batch = ToDevice(cpu_batch, device);
      sum += ToValues(model->ComputeLoss(model->Forward(batch.input), batch.targets));
    }
  }
  model->train();
  return batches.empty() ? sum : sum / static_cast<double>(batches.size());
}

// What a run trains: the model and optimizer from the checkpoint when resuming (its settings
// win over the flags), else from the flags, with the image size of the episodes when the flags
// leave it open.
struct TrainingRun {
  ModelConfig config;
  MsactModel model{nullptr};
  std::unique_ptr<torch::optim::AdamW> optimizer;
  int64_t start_step = 0;
  uint64_t seed = 0;
  std::optional<NormStats> resumed_stats;  ///< the resumed checkpoint's; unset for a new run
  TrainingState resumed_state;             ///< the resumed checkpoint's; step 0 for a new run
};

TrainingRun SetUpRun(const TrainConfig& config, const torch::Device& device) {
  TrainingRun run;
  ModelConfig& model_config = run.config;
  model_config = config.model;
  std::optional<LoadedCheckpoint> resumed;
  if (!config.resume_from.empty()) {
    resumed = LoadCheckpoint(config.resume_from, device);
    model_config = resumed->config;
    run.resumed_stats = resumed->stats;
    spdlog::info("resuming from {} (variant {}; model settings come from the checkpoint)",
                 config.resume_from, ToString(model_config.variant));
  } else if (model_config.image_height_px == 0 || model_config.image_width_px == 0) {
    fs::path first;
    for (const auto& entry : fs::directory_iterator(config.episode_dir)) {
      if (entry.path().extension() == ".hdf5" && (first.empty() || entry.path() < first)) {
        first = entry.path();
      }
    }
    if (first.empty()) throw DatasetError("no episodes in " + config.episode_dir);
    const EpisodeReader probe(first.string());
    model_config.image_height_px = probe.layout().image_height;
    model_config.image_width_px = probe.layout().image_width;
  }
  Validate(model_config);
  if (model_config.variant == Variant::kAct) model_config.attention_camera_names.clear();

  // LibTorch seeds its default generator from the OS: without this a run's initial weights,
  // and so its whole result, would differ from process to process.
  torch::manual_seed(config.seed);
  run.model = resumed ? resumed->model : MsactModel(model_config);
  MsactModel& model = run.model;
  if (!resumed) {
    if (config.resnet18_weights.empty()) {
      spdlog::warn(
          "*** NO PRETRAINED BACKBONE: the ResNet18 is randomly initialised. Pass "
          "--resnet18-weights resnet18-f37072fd.pth (torchvision's ImageNet weights) "
          "for the visual prior the paper relies on. ***");
    } else {
      LoadResnet18Weights(config.resnet18_weights, model->backbone());
      spdlog::info("ResNet18 ImageNet weights loaded from {}", config.resnet18_weights);
    }
  }
  model->to(device);
  model->train();
  run.optimizer =
      MakeOptimizer(model, LearningRates{config.lr, config.backbone_lr, config.attention_lr},
                    config.weight_decay);
  run.seed = config.seed;
  if (resumed) {
    run.resumed_state = LoadTrainingState(config.resume_from, run.optimizer.get());
    run.start_step = run.resumed_state.step;
    run.seed = run.resumed_state.seed;
  }
  return run;
}

}  // namespace

TrainSummary Train(const TrainConfig& config, const StopPredicate& should_stop) {
  if (config.steps < 1 || config.batch_size < 1 || config.threads < 1 ||
      config.checkpoint_interval < 1 || config.validation_interval < 1 || config.log_interval < 1) {
    throw PolicyConfigError("train: steps, batch, threads and intervals must be positive");
  }
  if (config.output_dir.empty()) throw PolicyConfigError("train: --output is required");
  torch::set_num_threads(config.threads);
  const torch::Device device(config.device);
  if (device.is_cuda() && !torch::cuda::is_available()) {
    throw PolicyConfigError("train: --device " + config.device + " but CUDA is not available");
  }
  const std::string slow = PrecisionSlowdownWarning(config.precision, device);
  if (!slow.empty()) spdlog::warn("{}", slow);
  const fs::path out_dir(config.output_dir);
  fs::create_directories(out_dir / "checkpoints");

  TrainingRun run = SetUpRun(config, device);
  const ModelConfig& model_config = run.config;
  MsactModel& model = run.model;
  const int64_t start_step = run.start_step;
  const uint64_t seed = run.seed;

  spdlog::info("loading episodes from {} (caching {} attention camera(s) at {}x{})",
               config.episode_dir, model_config.num_attention_cameras(),
               model_config.attention_image_height_px, model_config.attention_image_width_px);
  EpisodeDataset dataset(config.episode_dir, model_config, config.validation_fraction, seed,
                         config.frame_cache_mb);
  if (run.resumed_stats) dataset.UseNormStats(*run.resumed_stats);
  spdlog::info("{} training / {} validation episodes, {} ticks; variant {}, cameras {}, {}x{}",
               dataset.num_episodes(Split::kTrain), dataset.num_episodes(Split::kValidation),
               dataset.num_ticks(), ToString(model_config.variant),
               model_config.camera_names.size(), model_config.image_height_px,
               model_config.image_width_px);
  std::vector<TrainingBatch> validation;
  if (dataset.num_episodes(Split::kValidation) > 0) {
    for (int i = 0; i < config.validation_batches; ++i) {
      validation.push_back(dataset.MakeBatch(Split::kValidation, config.batch_size,
                                             StepSeed(seed ^ kValidationSalt, i)));
    }
  } else {
    spdlog::warn("no validation episodes (a single episode): validation is skipped");
  }

  TrainingLog log(out_dir, run.resumed_stats ? std::optional<int64_t>(start_step) : std::nullopt);
  log.RestorePending(run.resumed_state.pending_log_sum, run.resumed_state.pending_log_steps);

  TrainingState state;
  state.step = start_step;
  state.seed = seed;
  state.run_json = RunJson(config);
  auto save = [&](const fs::path& dir) {
    state.pending_log_sum = log.pending_sum();
    state.pending_log_steps = log.pending_steps();
    SaveCheckpoint(dir.string(), model, dataset.norm_stats(), run.optimizer.get(), &state);
  };

  TrainSummary summary;
  BatchPrefetcher prefetcher(&dataset, config.batch_size, seed, start_step, config.loader_threads,
                             config.prefetch_depth);
  ProgressBar progress("train " + ToString(model_config.variant), config.steps - start_step);
  const auto start_time = std::chrono::steady_clock::now();
  auto elapsed_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  };
  double wait_s = 0;  // waiting for the prefetcher, over this call's steps
  char suffix[200] = "";
  // A stop asked for while the episodes loaded (minutes at the paper's size) ends the run here.
  summary.stopped = start_step < config.steps && StopRequested(should_stop);
  for (int64_t step = start_step; step < config.steps && !summary.stopped; ++step) {
    const auto wait_start = std::chrono::steady_clock::now();
    TrainingBatch cpu_batch = prefetcher.Next();
    wait_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - wait_start).count();
    const TrainingBatch batch = ToDevice(cpu_batch, device);
    torch::manual_seed(StepSeed(seed ^ kTorchSeedSalt, step));
    LossValues v;
    {
      const AutocastScope autocast(config.precision, device);
      v = TrainStep(model, *run.optimizer, batch.input, batch.targets);
    }
    log.AddStep(v);
    const int64_t done = step + 1;
    state.step = done;
    if (done % config.log_interval == 0 || done == config.steps) {
      const LossValues mean = log.WriteTrainRow(done, elapsed_s());
      summary.final_train_loss = mean.total;
      std::snprintf(suffix, sizeof(suffix),
                    "loss %.4f (rec %.4f kl %.4f att %.4f) data wait %.1f%% peak %.1f GiB",
                    mean.total, mean.reconstruction, mean.kl, mean.attention,
                    100.0 * wait_s / std::max(elapsed_s(), 1e-9), PeakResidentMemoryMb() / 1024.0);
    }
    if (!validation.empty() && (done % config.validation_interval == 0 || done == config.steps)) {
      const LossValues val = Validate(model, validation, device, config.precision);
      log.WriteValidationRow(done, val, elapsed_s());
      summary.final_validation_loss = val.total;
      spdlog::info("step {}: validation total {:.4f} (rec {:.4f}, att {:.4f})", done, val.total,
                   val.reconstruction, val.attention);
      log.Plot();
    }
    if (done % config.checkpoint_interval == 0 && done != config.steps) {
      save(out_dir / "checkpoints" / CheckpointDirName(done));
      log.Plot();
    }
    progress.Update(done - start_step, suffix);
    if (done != config.steps && StopRequested(should_stop)) {
      summary.stopped = true;
      break;
    }
  }
  progress.Finish(suffix);
  summary.steps_done = state.step;
  summary.steps_per_s = static_cast<double>(state.step - start_step) / std::max(elapsed_s(), 1e-9);
  summary.data_wait_fraction = wait_s / std::max(elapsed_s(), 1e-9);
  summary.peak_resident_mb = PeakResidentMemoryMb();
  if (summary.stopped && state.step == start_step) {
    summary.final_checkpoint = config.resume_from;
    spdlog::warn("stopped before the first step{}",
                 config.resume_from.empty() ? std::string()
                                            : "; continue with --resume " + config.resume_from);
  } else if (summary.stopped) {
    summary.final_checkpoint = (out_dir / "checkpoints" / CheckpointDirName(state.step)).string();
    if (state.step % config.checkpoint_interval != 0) save(summary.final_checkpoint);
    log.Plot();
    spdlog::warn("stopped at step {} of {}: checkpoint {}; continue with --resume {}",
                 summary.steps_done, config.steps, summary.final_checkpoint,
                 summary.final_checkpoint);
  } else {
    summary.final_checkpoint = (out_dir / "final").string();
    save(summary.final_checkpoint);
    log.Plot();
    spdlog::info("done: {} steps, checkpoint {}, metrics {}, curve {}", summary.steps_done,
                 summary.final_checkpoint, log.csv_path().string(), log.png_path().string());
  }
  spdlog::info(
      "{:.3f} steps/s ({}), {:.1f}% of the time waiting for batches, peak resident "
      "memory {:.0f} MiB",
      summary.steps_per_s, ToString(config.precision), 100.0 * summary.data_wait_fraction,
      summary.peak_resident_mb);
  return summary;
}

}  // namespace msact::policy
