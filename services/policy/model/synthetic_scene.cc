#include "services/policy/model/synthetic_scene.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace msact::policy {
namespace {

constexpr double kTwoPi = 6.28318530717958647692;
constexpr double kActionCentre = 0.5;  // normalisation of positions used as actions
constexpr double kActionScale = 0.25;
constexpr double kMargin = 0.15;    // the disc stays within [kMargin, 1 - kMargin]
constexpr double kMinRadius = 0.2;  // of the disc's circular path
constexpr int kSyntheticJoints = 2;

torch::Tensor RenderFrame(const torch::Tensor& background, double x, double y, int radius_px) {
  const int64_t h = background.size(1), w = background.size(2);
  const torch::Tensor ys = torch::arange(h, torch::kFloat32).view({h, 1});
  const torch::Tensor xs = torch::arange(w, torch::kFloat32).view({1, w});
  const double cx = x * (w - 1), cy = y * (h - 1);
  const torch::Tensor disc =
      ((xs - cx).pow(2) + (ys - cy).pow(2) <= double(radius_px) * radius_px).unsqueeze(0);
  const torch::Tensor red = torch::tensor({230.0f, 30.0f, 30.0f}).view({3, 1, 1});
  return torch::where(disc, red, background);
}

constexpr int kHeldOutBatches = 4;
constexpr int kHeldOutBatchSize = 16;

// Mean L_rec over `batches` in eval mode (z = 0, no dropout); the model's mode is restored.
double HeldOutReconstruction(MsactModel& model, const std::vector<SyntheticBatch>& batches) {
  const bool was_training = model->is_training();
  model->eval();
  torch::NoGradGuard no_grad;
  double sum = 0;
  for (const SyntheticBatch& batch : batches) {
    const ModelOutput output = model->Forward(batch.input);
    sum += model->ComputeLoss(output, batch.targets).reconstruction.item<double>();
  }
  model->train(was_training);
  return sum / static_cast<double>(batches.size());
}

double Pearson(const torch::Tensor& a, const torch::Tensor& b) {
  const torch::Tensor da = a - a.mean(), db = b - b.mean();
  const double denom = std::sqrt(da.pow(2).sum().item<double>() * db.pow(2).sum().item<double>());
  return denom < 1e-12 ? 0.0 : (da * db).sum().item<double>() / denom;
}

}  // namespace

std::vector<SyntheticEpisode> MakeSyntheticEpisodes(const SyntheticSceneConfig& config) {
  std::mt19937_64 rng(config.seed);
  std::uniform_real_distribution<double> phase(0.0, kTwoPi);
  std::uniform_real_distribution<double> radius_dist(kMinRadius, 0.5 - kMargin);
  const int64_t h = config.height_px, w = config.width_px;
  // Static background: a smooth colour texture plus a green distractor square.
  const torch::Tensor ys = torch::arange(h, torch::kFloat32).view({1, h, 1});
  const torch::Tensor xs = torch::arange(w, torch::kFloat32).view({1, 1, w});
  const torch::Tensor channel_offset = torch::tensor({0.0f, 1.0f, 2.0f}).view({3, 1, 1});
  torch::Tensor background =
      110 + 25 * torch::sin(xs * 0.21 + channel_offset) * torch::cos(ys * 0.17 - channel_offset);
  background = background.expand({3, h, w}).clone();
  const int64_t side = std::max<int64_t>(4, h / 10);
  background.index_put_(
      {torch::indexing::Slice(), torch::indexing::Slice(h * 3 / 4, h * 3 / 4 + side),
       torch::indexing::Slice(w / 5, w / 5 + side)},
      torch::tensor({40.0f, 200.0f, 60.0f}).view({3, 1, 1}));

  std::vector<SyntheticEpisode> episodes;
  for (int e = 0; e < config.num_episodes; ++e) {
    const double start = phase(rng), radius = radius_dist(rng);
    std::vector<torch::Tensor> frames;
    std::vector<float> positions;
    for (int t = 0; t < config.episode_length; ++t) {
      const double angle = start + kTwoPi * t / config.episode_length;
      const double x = 0.5 + radius * std::cos(angle);
      const double y = 0.5 - radius * std::sin(angle);
      frames.push_back(RenderFrame(background, x, y, config.disc_radius_px));
      positions.push_back(static_cast<float>(x));
      positions.push_back(static_cast<float>(y));
    }
    episodes.push_back({torch::stack(frames).round().clamp(0, 255).to(torch::kUInt8),
                        torch::tensor(positions).view({config.episode_length, 2})});
  }
  return episodes;
}

SyntheticBatch SampleSyntheticBatch(const std::vector<SyntheticEpisode>& episodes,
                                    const ModelConfig& model_config, int batch_size,
                                    std::mt19937_64* rng) {
  if (model_config.num_joints != kSyntheticJoints || model_config.camera_names.size() != 1) {
    throw PolicyConfigError("the synthetic scene needs one camera and num_joints = 2");
  }
  const int64_t k = model_config.chunk_size;
  std::uniform_int_distribution<size_t> pick_episode(0, episodes.size() - 1);
  std::vector<torch::Tensor> images, actions, is_pad, future;
  for (int i = 0; i < batch_size; ++i) {
    const SyntheticEpisode& episode = episodes[pick_episode(*rng)];
    const int64_t length = episode.frames.size(0);
    const int64_t t = std::uniform_int_distribution<int64_t>(0, length - 1)(*rng);
    images.push_back(episode.frames[t]);
    // action[t] = position[t + 1] (the last tick repeats its own position).
    const torch::Tensor steps = torch::arange(t, t + k, torch::kLong);
    const torch::Tensor action_index = (steps + 1).clamp_max(length - 1);
    const torch::Tensor pad = steps >= length;
    actions.push_back(torch::where(
        pad.unsqueeze(1), torch::zeros({1, 2}),
        (episode.positions.index_select(0, action_index) - kActionCentre) / kActionScale));
    is_pad.push_back(pad);
    future.push_back(ResizeForAttention(episode.frames.index_select(0, steps.clamp_max(length - 1)),
                                        model_config));
  }
  SyntheticBatch batch;
  batch.input.qpos = torch::zeros({batch_size, kSyntheticJoints});
  batch.input.images = {torch::stack(images)};
  batch.targets.actions = torch::stack(actions);
  batch.targets.is_pad = torch::stack(is_pad);
  if (model_config.num_attention_cameras() > 0)
    batch.targets.future_frames = {torch::stack(future)};
  return batch;
}

TrackingFigure MeasureTracking(MsactModel& model, const std::vector<SyntheticEpisode>& episodes) {
  const bool was_training = model->is_training();
  model->eval();
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> points, positions;
  for (const auto& episode : episodes) {
    points.push_back(model->ExtractPoints(0, episode.frames));
    positions.push_back(episode.positions);
  }
  model->train(was_training);
  const torch::Tensor p = torch::cat(points), truth = torch::cat(positions);
  TrackingFigure figure;
  figure.correlation = -2.0;
  for (int64_t n = 0; n < p.size(1); ++n) {
    const double r = 0.5 * (Pearson(p.select(1, n).select(1, 0), truth.select(1, 0)) +
                            Pearson(p.select(1, n).select(1, 1), truth.select(1, 1)));
    if (r > figure.correlation) {
      figure.correlation = r;
      figure.best_point = static_cast<int>(n);
      figure.mean_error = (p.select(1, n) - truth).abs().mean().item<double>();
    }
  }
  return figure;
}

ModelConfig SmallSyntheticModelConfig(Variant variant, const SyntheticSceneConfig& scene) {
  ModelConfig c;
  c.variant = variant;
  c.camera_names = {"top"};
  c.attention_camera_names = {"top"};
  c.image_height_px = scene.height_px;
  c.image_width_px = scene.width_px;
  c.num_joints = kSyntheticJoints;
  c.backbone_base_channels = 8;
  c.hidden_dim = 32;
  c.num_heads = 2;
  c.feedforward_dim = 64;
  c.num_encoder_layers = 2;
  c.num_decoder_layers = 2;
  c.chunk_size = 8;
  c.latent_dim = 8;
  // A few hundred steps of a model this small fit the scene faster without dropout.
  c.dropout = 0.0;
  c.num_points = 4;
  c.attention_image_height_px = scene.height_px / 2;
  c.attention_image_width_px = scene.width_px / 2;
  c.attention_stage_channels = {8, 16, 16};
  Validate(c);
  return c;
}

SyntheticTrainingResult TrainOnSyntheticScene(const ModelConfig& model_config,
                                              const SyntheticSceneConfig& scene, int steps,
                                              int batch_size, const LearningRates& lr,
                                              uint64_t seed) {
  if (steps < 1) throw PolicyConfigError("steps must be >= 1");
  torch::manual_seed(seed);
  MsactModel model(model_config);
  model->train();
  auto optimizer = MakeOptimizer(model, lr, 1e-4);
  const std::vector<SyntheticEpisode> train = MakeSyntheticEpisodes(scene);
  SyntheticSceneConfig held_out_scene = scene;
  held_out_scene.seed = scene.seed + 1000;
  held_out_scene.num_episodes = std::max(2, scene.num_episodes / 4);
  const std::vector<SyntheticEpisode> held_out = MakeSyntheticEpisodes(held_out_scene);

  // Fixed held-out batches, scored before and after training in the inference condition.
  std::mt19937_64 held_out_rng(seed + 1);
  std::vector<SyntheticBatch> held_out_batches;
  for (int i = 0; i < kHeldOutBatches; ++i) {
    held_out_batches.push_back(
        SampleSyntheticBatch(held_out, model_config, kHeldOutBatchSize, &held_out_rng));
  }
  SyntheticTrainingResult result;
  result.initial_reconstruction = HeldOutReconstruction(model, held_out_batches);

  std::mt19937_64 rng(seed);
  const int window = std::max(1, steps / 10);
  for (int step = 0; step < steps; ++step) {
    const SyntheticBatch batch = SampleSyntheticBatch(train, model_config, batch_size, &rng);
    const LossValues loss = TrainStep(model, *optimizer, batch.input, batch.targets);
    if (step >= steps - window) result.final_attention += loss.attention / window;
  }
  result.final_reconstruction = HeldOutReconstruction(model, held_out_batches);
  if (model_config.num_attention_cameras() > 0) result.tracking = MeasureTracking(model, held_out);
  return result;
}

}  // namespace msact::policy
