#include "services/policy/runtime/serve_command.h"

#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "msact/arm_command_t.hpp"
#include "services/common/channels.h"
#include "services/common/flag_vocabulary.h"
#include "services/common/image_codec.h"
#include "services/common/image_size.h"
#include "services/common/lcm_node.h"
#include "services/common/logging.h"
#include "services/common/rate_loop.h"
#include "services/common/robot_spec.h"
#include "services/common/shutdown.h"
#include "services/policy/model/benchmark.h"
#include "services/policy/model/checkpoint.h"
#include "services/policy/model/precision.h"
#include "services/policy/runtime/attention_viz.h"
#include "services/policy/runtime/policy_engine.h"
#include "services/policy/runtime/policy_service.h"

namespace msact::policy {

CLI::App* AddServeCommand(CLI::App& app, ServeFlags* flags) {
  CLI::App* cmd = app.add_subcommand("serve", "Run a checkpoint as the LCM policy service");
  AddCommonOptions(cmd, &flags->common);
  cmd->add_option("--checkpoint", flags->checkpoint, "checkpoint directory")->required();
  cmd->add_option("--device", flags->device, "cpu | cuda | cuda:N")->capture_default_str();
  cmd->add_option("--threads", flags->threads, "torch CPU threads")->capture_default_str();
  cmd->add_option("--precision", flags->precision,
                  "fp32 | bf16 | fp16 (CUDA): autocast of the forward pass")
      ->capture_default_str();
  cmd->add_option("--answer", flags->answer,
                  "auto (wait in the sim's lockstep, else immediate) | wait | immediate")
      ->capture_default_str();
  AddDurationOption(cmd, "--max-frame-age", &flags->max_frame_age_us,
                    "use a frame only if captured within this of the state; older: no command");
  cmd->add_option("--ensemble-k", flags->ensemble_k, "temporal ensembling weight rate")
      ->capture_default_str();
  return cmd;
}

int RunServeCommand(const ServeFlags& flags) {
  SetupLogging("msact-policy", flags.common.log_level);
  InstallShutdownHandlers();
  PolicyEngine engine({flags.checkpoint, flags.device, flags.threads, flags.precision});
  const std::string slow =
      PrecisionSlowdownWarning(ParsePrecision(flags.precision), torch::Device(flags.device));
  if (!slow.empty()) spdlog::warn("{}", slow);
  LcmNode node(ResolveLcmUrl(flags.common.lcm_url), "msact-policy");
  PolicyServiceConfig config;
  config.answer = ParseAnswerMode(flags.answer);
  config.max_frame_age_us = flags.max_frame_age_us;
  config.ensemble_k = flags.ensemble_k;
  PolicyService service(config, &engine, &node, &DefaultClock());
  std::string cameras;
  for (const auto& c : engine.camera_names()) cameras += (cameras.empty() ? "" : ", ") + c;
  spdlog::info("serving {} ({}) on {}: cameras {} at {}x{}, listening on {}", flags.checkpoint,
               engine.variant(), engine.device(), cameras, engine.image_height_px(),
               engine.image_width_px(), node.url());
  service.Run(ShutdownRequested);
  spdlog::info("stopped after {} inferences, {} commands", service.inferences(),
               service.commands_published());
  return 0;
}

CLI::App* AddVizCommand(CLI::App& app, VizFlags* flags) {
  CLI::App* cmd = app.add_subcommand(
      "viz", "Draw POLICY_ATTENTION on a camera's frames and write them as PNG files");
  AddCommonOptions(cmd, &flags->common);
  cmd->add_option("--camera", flags->camera)->capture_default_str();
  cmd->add_option("--out", flags->out_dir, "output directory")->capture_default_str();
  cmd->add_option("--frames", flags->frames, "stop after this many images")->capture_default_str();
  AddDurationOption(cmd, "--timeout", &flags->timeout_s, "give up after this long");
  return cmd;
}

int RunVizCommand(const VizFlags& flags) {
  SetupLogging("msact-policy", flags.common.log_level);
  InstallShutdownHandlers();
  LcmNode node(ResolveLcmUrl(flags.common.lcm_url), "msact-policy-viz");
  AttentionViewer viewer(flags.camera, flags.out_dir, flags.frames, &node);
  const int64_t deadline =
      DefaultClock().MonotonicNs() + static_cast<int64_t>(flags.timeout_s * 1e9);
  node.Spin(50, [&] { return viewer.done() || DefaultClock().MonotonicNs() > deadline; });
  std::printf("wrote %d attention images to %s\n", viewer.written(), flags.out_dir.c_str());
  return viewer.written() > 0 ? 0 : 1;
}

CLI::App* AddEndToEndBenchCommand(CLI::App& app, EndToEndBenchFlags* flags) {
  CLI::App* cmd = app.add_subcommand(
      "bench-e2e", "Time the service end to end (input arrival -> command), by stage");
  cmd->add_option("--variant", flags->variant, "act | sa | msact (ACT is timed too)");
  cmd->add_option("--cameras", flags->cameras, "1..4 cameras, JPEG 480x640 frames");
  cmd->add_option("--image", flags->image, "camera and model resolution HxW")
      ->check(ImageSizeCheck());
  cmd->add_option("--device", flags->device)->capture_default_str();
  cmd->add_option("--threads", flags->threads)->capture_default_str();
  cmd->add_option("--precision", flags->precision, "fp32 | bf16 | fp16 (CUDA)")
      ->capture_default_str();
  cmd->add_option("--iterations", flags->iterations)->capture_default_str();
  cmd->add_option("--warmup", flags->warmup)->capture_default_str();
  return cmd;
}

namespace {

struct EndToEndFigures {
  double p50_ms = 0, p99_ms = 0;
  policy_status_t stages;  // means and p99 per stage over the timed iterations
};

// One variant under test: a freshly initialised checkpoint, the real engine and service on
// memq://, JPEG frames of a rendered-like pattern, the service in wait mode. The variants of a
// run take turns, one observation each, so that a change in the machine's load hits them alike.
class EndToEndSubject {
 public:
  EndToEndSubject(const EndToEndBenchFlags& flags, Variant variant, int height, int width)
      : dir_((std::filesystem::temp_directory_path() /
              ("msact_bench_e2e_" + ToString(variant) + std::to_string(getpid())))
                 .string()),
        config_(MakeConfig(flags, variant, height, width)),
        engine_(
            {SaveRandomCheckpoint(dir_, config_), flags.device, flags.threads, flags.precision}),
        node_("memq://", "msact-policy-bench"),
        service_(MakeServiceConfig(), &engine_, &node_, &DefaultClock()) {
    node_.Subscribe<arm_command_t>(
        kCommandChannel, [this](const arm_command_t&, const ReceiveInfo&) {
          latencies_ms_.push_back((DefaultClock().MonotonicNs() - published_ns_) / 1e6f);
        });
    Image pattern(width, height, PixelFormat::kRgb8);
    for (size_t i = 0; i < pattern.data.size(); ++i) {
      pattern.data[i] = static_cast<uint8_t>(i * 7 % 251);
    }
    ImageCodec codec;
    frame_.width = width;
    frame_.height = height;
    frame_.pixel_format = image_t::PIXEL_FORMAT_JPEG;
    frame_.data = codec.EncodeJpeg(ImageView::Of(pattern), 90);
    frame_.size = static_cast<int32_t>(frame_.data.size());
    state_.num_joints = config_.num_joints;
    state_.joint_names.assign(aloha::JointNames().begin(), aloha::JointNames().end());
    state_.position.assign(config_.num_joints, 0.1);
    state_.velocity.assign(config_.num_joints, 0);
    state_.effort.assign(config_.num_joints, 0);
    state_.status = arm_state_t::STATUS_OK;
  }
  ~EndToEndSubject() { std::filesystem::remove_all(dir_); }
  EndToEndSubject(const EndToEndSubject&) = delete;
  EndToEndSubject& operator=(const EndToEndSubject&) = delete;

  /// Publishes one observation (every camera, then the state) and serves until its command.
  void RunOnce() {
    const int64_t utime = DefaultClock().NowUtime();
    for (const auto& camera : config_.camera_names) {
      frame_.utime = utime;
      frame_.camera_name = camera;
      node_.Publish(CameraChannel(camera), &frame_);
    }
    state_.utime = utime;
    node_.Publish(kStateChannel, &state_);
    published_ns_ = DefaultClock().MonotonicNs();  // the last input leaves now
    const size_t before = latencies_ms_.size();
    const int64_t give_up_ns = DefaultClock().MonotonicNs() + 120'000'000'000LL;
    while (latencies_ms_.size() == before) {
      service_.Poll(1);
      if (DefaultClock().MonotonicNs() > give_up_ns) {
        throw std::runtime_error("bench-e2e: the service answered no command within 120 s");
      }
    }
  }
  void ForgetWarmUp() { latencies_ms_.clear(); }

  const std::vector<float>& latencies_ms() const { return latencies_ms_; }
  EndToEndFigures Figures() {
    EndToEndFigures figures;
    figures.p50_ms = Percentile(latencies_ms_, 50);
    figures.p99_ms = Percentile(latencies_ms_, 99);
    figures.stages = service_.MakeStatus();  // includes the warm-up iterations
    return figures;
  }

 private:
  static ModelConfig MakeConfig(const EndToEndBenchFlags& flags, Variant variant, int height,
                                int width) {
    ModelConfig config;
    config.variant = variant;
    const std::vector<std::string> all = {"top", "front", "left_wrist", "right_wrist"};
    config.camera_names.assign(all.begin(), all.begin() + std::clamp(flags.cameras, 1, 4));
    config.attention_camera_names = DefaultAttentionCameras(config.camera_names);
    config.image_height_px = height;
    config.image_width_px = width;
    return config;
  }
  static std::string SaveRandomCheckpoint(const std::string& dir, const ModelConfig& config) {
    MsactModel model(config);
    NormStats stats;
    stats.qpos_mean.assign(config.num_joints, 0.f);
    stats.qpos_std.assign(config.num_joints, 1.f);
    stats.action_mean = stats.qpos_mean;
    stats.action_std = stats.qpos_std;
    SaveCheckpoint(dir, model, stats);
    return dir;
  }
  static PolicyServiceConfig MakeServiceConfig() {
    PolicyServiceConfig config;
    config.answer = AnswerMode::kWait;
    config.status_period_us = int64_t{1} << 50;  // keep every sample for the summary
    return config;
  }

  std::string dir_;
  ModelConfig config_;
  PolicyEngine engine_;
  LcmNode node_;
  PolicyService service_;
  image_t frame_;
  arm_state_t state_;
  std::vector<float> latencies_ms_;
  int64_t published_ns_ = 0;
};

}  // namespace

void PrintFigures(const char* name, const EndToEndFigures& f) {
  std::printf("%-6s: end-to-end p50 %.1f ms p99 %.1f ms; stage means:", name, f.p50_ms, f.p99_ms);
  double model_ms = 0, other_ms = 0;
  for (int s = 0; s < f.stages.num_stages; ++s) {
    std::printf(" %s %.2f", f.stages.stage_names[s].c_str(), f.stages.stage_mean_ms[s]);
    (f.stages.stage_names[s] == "model" ? model_ms : other_ms) += f.stages.stage_mean_ms[s];
  }
  std::printf(" ms; non-model stages add %.1f%% to the model's time\n",
              model_ms > 0 ? 100 * other_ms / model_ms : 0.0);
}

int RunEndToEndBenchCommand(const EndToEndBenchFlags& flags) {
  int height = 0, width = 0;
  ParseImageSize(flags.image, &height, &width);
  spdlog::set_level(spdlog::level::warn);
  std::printf(
      "msact-policy bench-e2e: %d camera(s), %dx%d JPEG, device %s, %d threads, %d "
      "iterations\n",
      flags.cameras, height, width, flags.device.c_str(), flags.threads, flags.iterations);
  const Variant variant = ParseVariant(flags.variant);
  std::vector<std::unique_ptr<EndToEndSubject>> subjects;
  subjects.push_back(std::make_unique<EndToEndSubject>(flags, Variant::kAct, height, width));
  if (variant != Variant::kAct) {
    subjects.push_back(std::make_unique<EndToEndSubject>(flags, variant, height, width));
  }
  for (int i = 0; i < flags.warmup + flags.iterations; ++i) {
    for (auto& subject : subjects) {
      if (i == flags.warmup) subject->ForgetWarmUp();
      subject->RunOnce();
    }
  }
  PrintFigures("act", subjects[0]->Figures());
  if (subjects.size() == 1) return 0;
  PrintFigures(ToString(variant).c_str(), subjects[1]->Figures());
  const auto& act = subjects[0]->latencies_ms();
  const auto& other = subjects[1]->latencies_ms();
  std::printf("%s/act end-to-end ratio (median over back-to-back observations): %.3f\n",
              ToString(variant).c_str(),
              PairedRatio({act.begin(), act.end()}, {other.begin(), other.end()}));
  return 0;
}

}  // namespace msact::policy
