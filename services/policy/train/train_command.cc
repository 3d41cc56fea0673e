#include "services/policy/train/train_command.h"

#include <fstream>
#include <iterator>
#include <sstream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "services/common/exit_codes.h"
#include "services/common/flag_vocabulary.h"
#include "services/common/image_size.h"
#include "services/common/logging.h"
#include "services/common/shutdown.h"

namespace msact::policy {
namespace {

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace

CLI::App* AddTrainCommand(CLI::App& app, TrainFlags* flags) {
  CLI::App* cmd = app.add_subcommand("train", "Train act / sa / msact on ACT-format episodes");
  TrainConfig& c = flags->config;
  cmd->add_option("--episodes", c.episode_dir, "directory of episode_*.hdf5")->required();
  cmd->add_option("--output", c.output_dir, "run directory (checkpoints, metrics, curve)")
      ->required();
  cmd->add_option("--variant", flags->variant,
                  "act | sa | msact (default: --model-config's, else msact)");
  cmd->add_option(
      "--cameras", flags->cameras,
      "comma-separated camera names, input order (default: --model-config's, else top)");
  cmd->add_option("--attention-cameras", flags->attention_cameras,
                  "cameras with an attention module (default: --model-config's, else top and front "
                  "where present)");
  cmd->add_option("--image", flags->image,
                  "resize frames to HxW [px] (default: as stored, whatever --model-config says; "
                  "smaller for CPU machines)")
      ->check(ImageSizeCheck());
  cmd->add_option("--model-config", flags->model_config_json,
                  "ModelConfig JSON file (e.g. a checkpoint's config.json \"model\") as the base");
  cmd->add_option("--chunk-size", flags->chunk_size, "K, predicted steps (over --model-config)");
  cmd->add_option("--kl-weight", flags->kl_weight, "beta (over --model-config)");
  cmd->add_option("--attention-loss-weight", flags->attention_loss_weight,
                  "weight of L_att (over --model-config)");
  cmd->add_option("--attention-target-stride", flags->attention_target_stride,
                  "L_att at every s-th future step (default 1: all K, the paper's; over "
                  "--model-config)");
  cmd->add_flag("--recompute-attention-targets", flags->recompute_attention_targets,
                "recompute the attention modules' activations over the L_att targets in the "
                "backward: less memory, one more forward of them (exact; over --model-config)");
  cmd->add_option("--steps", c.steps, "total optimisation steps");
  cmd->add_option("--batch", c.batch_size, "batch size");
  cmd->add_option("--lr", c.lr, "AdamW learning rate");
  cmd->add_option("--backbone-lr", c.backbone_lr, "learning rate of ResNet18 layer2..4");
  cmd->add_option(
      "--attention-lr", c.attention_lr,
      "learning rate of the attention-point modules (keep it <= 1e-4 when raising --lr)");
  cmd->add_option("--weight-decay", c.weight_decay, "AdamW weight decay");
  cmd->add_option("--seed", c.seed, "seed of the split, sampling, dropout and CVAE noise");
  cmd->add_option("--device", c.device, "cpu | cuda | cuda:N");
  cmd->add_option("--threads", c.threads, "torch intra-op threads");
  cmd->add_option("--loader-threads", c.loader_threads, "background batch builders");
  cmd->add_option("--frame-cache-mb", c.frame_cache_mb,
                  "most the decoded frames held in RAM may take [MiB] (default: half the "
                  "available memory; 0: decode from the files for every sample)");
  cmd->add_option("--precision", flags->precision,
                  "fp32 | bf16 | fp16 (CUDA): autocast of matrix products and convolutions");
  cmd->add_option("--validation-fraction", c.validation_fraction, "share of episodes held out");
  cmd->add_option("--validation-interval", c.validation_interval, "steps between validations");
  cmd->add_option("--checkpoint-interval", c.checkpoint_interval, "steps between checkpoints");
  cmd->add_option("--log-interval", c.log_interval, "steps per metrics.csv row");
  cmd->add_option("--resnet18-weights", c.resnet18_weights,
                  "torchvision resnet18-*.pth (ImageNet); without it the backbone is random");
  cmd->add_option("--resume", c.resume_from, "training checkpoint directory to continue from");
  cmd->add_option("--log-level", flags->log_level, "trace|debug|info|warn|error");
  return cmd;
}

TrainConfig ResolveTrainConfig(const TrainFlags& flags) {
  TrainConfig config = flags.config;
  ModelConfig& m = config.model;
  bool file_names_attention_cameras = false;
  if (!flags.model_config_json.empty()) {
    std::ifstream in(flags.model_config_json);
    if (!in) throw PolicyConfigError("cannot read " + flags.model_config_json);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    m = ModelConfigFromJson(text);
    file_names_attention_cameras = nlohmann::json::parse(text).contains("attention_camera_names");
  }
  if (flags.chunk_size) m.chunk_size = *flags.chunk_size;
  if (flags.kl_weight) m.kl_weight = *flags.kl_weight;
  if (flags.attention_loss_weight) m.attention_loss_weight = *flags.attention_loss_weight;
  if (flags.attention_target_stride) m.attention_target_stride = *flags.attention_target_stride;
  if (flags.recompute_attention_targets) m.recompute_attention_targets = true;
  if (flags.variant) m.variant = ParseVariant(*flags.variant);
  config.precision = ParsePrecision(flags.precision);
  if (flags.cameras) m.camera_names = SplitList(*flags.cameras);
  if (flags.attention_cameras) {
    m.attention_camera_names = SplitList(*flags.attention_cameras);
  } else if (flags.cameras || !file_names_attention_cameras ||
             (m.attention_camera_names.empty() && m.variant != Variant::kAct)) {
    // An ACT checkpoint's model has none: trained as sa or msact it gets the default ones.
    m.attention_camera_names = DefaultAttentionCameras(m.camera_names);
  }
  // The image size is the data's (resized to --image, else as stored), not the model file's:
  // a file that does not name one would otherwise resize every frame to the default 480x640.
  m.image_height_px = 0;
  m.image_width_px = 0;
  if (!flags.image.empty()) {
    try {
      ParseImageSize(flags.image, &m.image_height_px, &m.image_width_px);
    } catch (const std::invalid_argument& error) {
      throw PolicyConfigError(std::string("--image: ") + error.what());
    }
  }
  return config;
}

int RunTrainCommand(const TrainFlags& flags) {
  SetupLogging("msact-policy-train", flags.log_level);
  // Ctrl-C, SIGTERM from the experiment runner, or a closed terminal loses none of the steps done.
  InstallShutdownHandlers();
  const TrainSummary summary = Train(ResolveTrainConfig(flags), ShutdownRequested);
  if (summary.stopped) return kExitStopped;
  spdlog::info("final train loss {:.4f}, validation {:.4f}", summary.final_train_loss,
               summary.final_validation_loss);
  return kExitOk;
}

}  // namespace msact::policy
