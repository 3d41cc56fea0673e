#include "services/policy/model/msact_model.h"

#include <stdexcept>

#include "services/policy/model/position_encoding.h"
#include "services/policy/model/transformer.h"

namespace msact::policy {
namespace {

using torch::indexing::None;
using torch::indexing::Slice;

// ImageNet statistics the ResNet18 prior was trained with (torchvision), RGB.
constexpr float kImageNetMean[3] = {0.485f, 0.456f, 0.406f};
constexpr float kImageNetStd[3] = {0.229f, 0.224f, 0.225f};

void Check(bool condition, const std::string& what) {
  if (!condition) throw std::invalid_argument("MsactModel: " + what);
}

std::string ShapeOf(const torch::Tensor& t) {
  std::string s = "(";
  for (int64_t i = 0; i < t.dim(); ++i) s += (i ? ", " : "") + std::to_string(t.size(i));
  return s + ")";
}

// Masked mean of |a - b| over entries where `valid` (broadcastable to a) is 1.
torch::Tensor MaskedL1(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& valid) {
  const torch::Tensor weight = valid.expand_as(a);
  return ((a - b).abs() * weight).sum() / weight.sum().clamp_min(1.0);
}

}  // namespace

MsactModelImpl::MsactModelImpl(const ModelConfig& config) : config_(config) {
  Validate(config_);
  if (config_.variant == Variant::kAct) config_.attention_camera_names.clear();
  const ModelConfig& c = config_;
  const int64_t d = c.hidden_dim;
  for (const auto& name : c.attention_camera_names) {
    for (size_t i = 0; i < c.camera_names.size(); ++i) {
      if (c.camera_names[i] == name) attention_camera_index_.push_back(static_cast<int>(i));
    }
  }
  backbone_ = register_module("backbone", ResNet18Backbone(c.backbone_base_channels));
  input_proj_ = register_module(
      "input_proj", torch::nn::Conv2d(torch::nn::Conv2dOptions(backbone_->num_channels(), d, 1)));
  state_proj_ = register_module("input_proj_robot_state", torch::nn::Linear(c.num_joints, d));
  latent_out_proj_ = register_module("latent_out_proj", torch::nn::Linear(c.latent_dim, d));
  additional_pos_embed_ = register_parameter("additional_pos_embed", torch::randn({2, d}));
  query_embed_ = register_parameter("query_embed", torch::randn({c.chunk_size, d}));
  encoder_layers_ = register_module("encoder", torch::nn::ModuleList());
  for (int i = 0; i < c.num_encoder_layers; ++i) encoder_layers_->push_back(EncoderLayer(c));
  decoder_layers_ = register_module("decoder", torch::nn::ModuleList());
  for (int i = 0; i < c.num_decoder_layers; ++i) decoder_layers_->push_back(DecoderLayer(c));
  decoder_norm_ =
      register_module("decoder_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  action_head_ = register_module("action_head", torch::nn::Linear(d, c.num_joints));

  cls_embed_ = register_parameter("cls_embed", torch::randn({1, d}));
  cvae_action_proj_ = register_module("encoder_action_proj", torch::nn::Linear(c.num_joints, d));
  cvae_state_proj_ = register_module("encoder_joint_proj", torch::nn::Linear(c.num_joints, d));
  cvae_layers_ = register_module("cvae_encoder", torch::nn::ModuleList());
  for (int i = 0; i < c.num_encoder_layers; ++i) cvae_layers_->push_back(EncoderLayer(c));
  latent_proj_ = register_module("latent_proj", torch::nn::Linear(d, 2 * c.latent_dim));

  attention_ = register_module("attention", torch::nn::ModuleList());
  point_projs_ = register_module("point_proj", torch::nn::ModuleList());
  point_heads_ = register_module("point_head", torch::nn::ModuleList());
  for (int a = 0; a < c.num_attention_cameras(); ++a) {
    attention_->push_back(SpatialAttention(c));
    point_projs_->push_back(torch::nn::Linear(2, d));
    point_heads_->push_back(torch::nn::Linear(d, 2 * c.num_points));
  }
  // DETR initialises transformer matrices with Xavier uniform.
  for (auto* list : {&encoder_layers_, &decoder_layers_, &cvae_layers_}) {
    for (auto& p : (*list)->parameters()) {
      if (p.dim() > 1) torch::nn::init::xavier_uniform_(p);
    }
  }
}

torch::Tensor MsactModelImpl::Normalise(const torch::Tensor& images) const {
  // (x / 255 - mean) / std as x * scale + shift, in one new tensor: the L_att targets pass
  // B x K frames through here, and every extra full-size temporary costs a pass over memory.
  const bool is_uint8 = images.scalar_type() == torch::kUInt8;
  const auto options = torch::TensorOptions().dtype(torch::kFloat32).device(images.device());
  std::vector<float> scale(3), shift(3);
  for (int c = 0; c < 3; ++c) {
    scale[c] = (is_uint8 ? 1.0f / 255.0f : 1.0f) / kImageNetStd[c];
    shift[c] = -kImageNetMean[c] / kImageNetStd[c];
  }
  const torch::Tensor scale_t = torch::tensor(scale, options).view({1, 3, 1, 1});
  const torch::Tensor shift_t = torch::tensor(shift, options).view({1, 3, 1, 1});
  if (is_uint8) return images.to(torch::kFloat32).mul_(scale_t).add_(shift_t);
  return torch::addcmul(shift_t, images.to(torch::kFloat32), scale_t);
}

torch::Tensor MsactModelImpl::EncodeLatent(const torch::Tensor& qpos,
                                           const TrainingTargets& targets, torch::Tensor* mu,
                                           torch::Tensor* logvar) {
  // LibTorch 1.13 has no CPU masked_fill for the bfloat16 scores that the key padding mask
  // needs, so under CPU autocast this encoder (training only) runs in float32.
  const c10::impl::ExcludeDispatchKeyGuard no_cpu_autocast(c10::DispatchKey::AutocastCPU);
  const ModelConfig& c = config_;
  const int64_t b = qpos.size(0), k = c.chunk_size;
  Check(targets.actions.sizes() == torch::IntArrayRef({b, k, c.num_joints}),
        "actions must be (B, K, J), got " + ShapeOf(targets.actions));
  Check(targets.is_pad.sizes() == torch::IntArrayRef({b, k}) &&
            targets.is_pad.scalar_type() == torch::kBool,
        "is_pad must be bool (B, K), got " + ShapeOf(targets.is_pad));
  const torch::Tensor cls = cls_embed_.unsqueeze(0).expand({b, 1, c.hidden_dim});
  torch::Tensor x =
      torch::cat({cls, cvae_state_proj_(qpos).unsqueeze(1), cvae_action_proj_(targets.actions)}, 1)
          .transpose(0, 1);  // (K + 2, B, D)
  const torch::Tensor mask =
      torch::cat({torch::zeros({b, 2}, targets.is_pad.options()), targets.is_pad}, 1);
  const torch::Tensor pos = SinusoidTable(k + 2, c.hidden_dim).to(qpos.device()).unsqueeze(1);
  for (auto& layer : *cvae_layers_) x = layer->as<EncoderLayerImpl>()->forward(x, pos, mask);
  const torch::Tensor latent_info = latent_proj_(x[0]);
  *mu = latent_info.index({Slice(), Slice(0, c.latent_dim)});
  *logvar = latent_info.index({Slice(), Slice(c.latent_dim, None)});
  return *mu + (*logvar / 2).exp() * torch::randn_like(*mu);
}

ModelOutput MsactModelImpl::Forward(const ModelInput& input, const TrainingTargets* targets) {
  const ModelConfig& c = config_;
  const int64_t num_cameras = static_cast<int64_t>(c.camera_names.size());
  Check(input.qpos.dim() == 2 && input.qpos.size(1) == c.num_joints,
        "qpos must be (B, " + std::to_string(c.num_joints) + "), got " + ShapeOf(input.qpos));
  Check(static_cast<int64_t>(input.images.size()) == num_cameras,
        "expected " + std::to_string(num_cameras) + " camera images, got " +
            std::to_string(input.images.size()));
  const int64_t b = input.qpos.size(0), d = c.hidden_dim;
  for (const auto& image : input.images) {
    Check(image.sizes() == torch::IntArrayRef({b, 3, c.image_height_px, c.image_width_px}),
          "images must be (B, 3, " + std::to_string(c.image_height_px) + ", " +
              std::to_string(c.image_width_px) + "), got " + ShapeOf(image));
  }
  const torch::Device device = input.qpos.device();
  const torch::Tensor qpos = input.qpos.to(torch::kFloat32);

  ModelOutput out;
  const torch::Tensor z = (targets != nullptr && is_training())
                              ? EncodeLatent(qpos, *targets, &out.mu, &out.logvar)
                              : torch::zeros({b, c.latent_dim}, qpos.options());
  std::vector<torch::Tensor> tokens{torch::stack({latent_out_proj_(z), state_proj_(qpos)}, 0)};
  std::vector<torch::Tensor> positions{additional_pos_embed_.unsqueeze(1)};
  for (int a = 0; a < c.num_attention_cameras(); ++a) {
    const torch::Tensor points = ExtractPoints(a, input.images[attention_camera_index_[a]]);
    out.current_points.push_back(points);
    tokens.push_back(point_projs_[a]->as<torch::nn::LinearImpl>()->forward(points).transpose(0, 1));
  }
  if (targets != nullptr && is_training() && torch::GradMode::is_enabled() &&
      c.recompute_attention_targets && !c.detach_attention_targets && HasAttentionLoss()) {
    // Before the backbone and transformer, so that this extraction's transient buffers are
    // freed before their activations are allocated; after the current frames' points, so that
    // the batch norms' running statistics see the two batches in ComputeLoss's order.
    torch::NoGradGuard no_graph;
    for (int a = 0; a < c.num_attention_cameras(); ++a) {
      out.attention_targets.push_back(AttentionTargets(a, *targets).requires_grad_(true));
    }
  }
  if (c.num_attention_cameras() > 0) {
    positions.push_back(SinusoidTable(int64_t{c.num_attention_cameras()} * c.num_points, d)
                            .to(device)
                            .unsqueeze(1));
  }

  // One backbone pass over all cameras: (C * B, 3, H, W) -> (C * h * w, B, D) tokens.
  // Concatenated before normalising (uint8 is a quarter of the bytes), unless dtypes differ.
  bool same_dtype = true;
  for (const auto& image : input.images) {
    same_dtype = same_dtype && image.scalar_type() == input.images[0].scalar_type();
  }
  torch::Tensor normalised;
  if (same_dtype) {
    normalised = Normalise(num_cameras == 1 ? input.images[0] : torch::cat(input.images, 0));
  } else {
    std::vector<torch::Tensor> per_camera;
    for (const auto& image : input.images) per_camera.push_back(Normalise(image));
    normalised = torch::cat(per_camera, 0);
  }
  const torch::Tensor features = input_proj_(backbone_(normalised));
  const int64_t fh = features.size(2), fw = features.size(3);
  tokens.push_back(features.view({num_cameras, b, d, fh * fw})
                       .permute({0, 3, 1, 2})
                       .reshape({num_cameras * fh * fw, b, d}));
  positions.push_back(SinePositionEmbedding2d(fh, fw, d, device)
                          .view({d, fh * fw})
                          .t()
                          .repeat({num_cameras, 1})
                          .unsqueeze(1));

  torch::Tensor memory = torch::cat(tokens, 0);
  const torch::Tensor pos = torch::cat(positions, 0);
  for (auto& layer : *encoder_layers_) {
    memory = layer->as<EncoderLayerImpl>()->forward(memory, pos, {});
  }
  const torch::Tensor query_pos = query_embed_.unsqueeze(1);
  torch::Tensor hs = torch::zeros({c.chunk_size, b, d}, memory.options());
  torch::Tensor cross_weights;  // of the last layer, at inference only (it costs a little)
  for (size_t l = 0; l < decoder_layers_->size(); ++l) {
    const bool last = l + 1 == decoder_layers_->size();
    hs = decoder_layers_[l]->as<DecoderLayerImpl>()->forward(
        hs, memory, pos, query_pos, last && !is_training() ? &cross_weights : nullptr);
  }
  if (cross_weights.defined()) {
    // Token order: [latent, joints, points of every attention camera, camera features].
    const torch::Tensor per_token = cross_weights.to(torch::kFloat32).mean(1);  // (B, L)
    const std::vector<int64_t> counts = ModalityTokenCounts(c, fh * fw);
    std::vector<torch::Tensor> intensity;
    int64_t first = 0;
    for (int64_t count : counts) {
      intensity.push_back(per_token.narrow(1, first, count).sum(1) / static_cast<double>(count));
      first += count;
    }
    out.modality_intensity = torch::stack(intensity, 1);
    out.modality_token_counts = counts;
  }
  hs = NormF32(decoder_norm_, hs).transpose(0, 1);  // (B, K, D), the last decoder layer's output

  out.actions = action_head_(hs);
  for (int a = 0; a < c.num_attention_cameras(); ++a) {
    out.future_points.push_back(point_heads_[a]->as<torch::nn::LinearImpl>()->forward(hs).view(
        {b, c.chunk_size, c.num_points, 2}));
  }
  return out;
}

std::vector<std::string> ModalityNames(const ModelConfig& config) {
  if (config.num_attention_cameras() == 0) return {"latent", "joints", "camera"};
  return {"latent", "joints", "points", "camera"};
}

std::vector<int64_t> ModalityTokenCounts(const ModelConfig& config, int64_t feature_tokens) {
  const int64_t cameras = static_cast<int64_t>(config.camera_names.size());
  if (config.num_attention_cameras() == 0) return {1, 1, cameras * feature_tokens};
  return {1, 1, int64_t{config.num_attention_cameras()} * config.num_points,
          cameras * feature_tokens};
}

torch::Tensor MsactModelImpl::ExtractPoints(int attention_index, const torch::Tensor& frames) {
  Check(attention_index >= 0 && attention_index < config_.num_attention_cameras(),
        "no attention camera " + std::to_string(attention_index));
  const bool at_attention_size = frames.size(-2) == config_.attention_image_height_px &&
                                 frames.size(-1) == config_.attention_image_width_px;
  return attention_[attention_index]->as<SpatialAttentionImpl>()->forward(
      Normalise(at_attention_size ? frames : ResizeForAttention(ToUnitFloat(frames), config_)));
}

torch::Tensor AttentionTargetSteps(const ModelConfig& config, const torch::Tensor& per_step) {
  if (config.attention_target_stride == 1) return per_step;
  return per_step.slice(1, 0, c10::nullopt, config.attention_target_stride);
}

bool MsactModelImpl::HasAttentionLoss() const {
  return config_.num_attention_cameras() > 0 && config_.attention_loss_weight > 0;
}

torch::Tensor MsactModelImpl::AttentionTargets(int a, const TrainingTargets& targets) {
  const ModelConfig& c = config_;
  Check(static_cast<int>(targets.future_frames.size()) == c.num_attention_cameras(),
        "expected future frames for " + std::to_string(c.num_attention_cameras()) +
            " attention cameras");
  const torch::Tensor& frames = targets.future_frames[a];
  const int64_t b = targets.is_pad.size(0), k = targets.is_pad.size(1);
  Check(frames.dim() == 5 && frames.size(0) == b && frames.size(1) == k && frames.size(2) == 3,
        "future frames must be (B, K, 3, h, w), got " + ShapeOf(frames));
  const torch::Tensor steps = AttentionTargetSteps(c, frames);
  return ExtractPoints(a, steps.flatten(0, 1)).view({b, steps.size(1), c.num_points, 2});
}

LossTerms MsactModelImpl::ComputeLoss(const ModelOutput& output, const TrainingTargets& targets) {
  const ModelConfig& c = config_;
  const torch::Tensor valid = (~targets.is_pad).to(torch::kFloat32);  // (B, K)
  LossTerms loss;
  loss.reconstruction = MaskedL1(output.actions, targets.actions, valid.unsqueeze(-1));
  loss.kl =
      output.mu.defined()
          ? (-0.5 * (1 + output.logvar - output.mu.pow(2) - output.logvar.exp())).sum(1).mean()
          : torch::zeros({}, valid.options());
  loss.attention = torch::zeros({}, valid.options());
  // Without L_att (weight 0) the points of the K future frames are not extracted at all: they
  // are most of a step's cost and would only be multiplied by 0.
  if (HasAttentionLoss()) {
    const torch::Tensor valid_steps = AttentionTargetSteps(c, valid);  // (B, K')
    const std::vector<int64_t> mask_shape{valid_steps.size(0), valid_steps.size(1), 1, 1};
    std::vector<torch::Tensor> per_camera;
    for (int a = 0; a < c.num_attention_cameras(); ++a) {
      torch::Tensor target;
      if (!output.attention_targets.empty()) {
        target = output.attention_targets[a];
      } else if (c.detach_attention_targets) {
        torch::NoGradGuard no_grad;
        target = AttentionTargets(a, targets);
      } else {
        target = AttentionTargets(a, targets);
      }
      per_camera.push_back(MaskedL1(AttentionTargetSteps(c, output.future_points[a]), target,
                                    valid_steps.view(mask_shape)));
    }
    loss.attention = torch::stack(per_camera).mean();
  }
  loss.total =
      loss.reconstruction + c.kl_weight * loss.kl + c.attention_loss_weight * loss.attention;
  return loss;
}

void MsactModelImpl::Backward(const LossTerms& loss, const ModelOutput& output,
                              const TrainingTargets& targets) {
  loss.total.backward();
  for (size_t a = 0; a < output.attention_targets.size(); ++a) {
    const torch::Tensor gradient = output.attention_targets[a].grad();
    if (!gradient.defined()) continue;
    // Forward's extraction has updated the batch norms' running statistics for this batch
    // already.
    std::vector<torch::Tensor> statistics = attention_[a]->buffers();
    std::vector<torch::Tensor> kept;
    {
      torch::NoGradGuard no_grad;
      for (const torch::Tensor& buffer : statistics) kept.push_back(buffer.clone());
    }
    AttentionTargets(static_cast<int>(a), targets).backward(gradient);
    // After the backward: the batch norms' backward reads the statistics' versions it saw.
    torch::NoGradGuard no_grad;
    for (size_t i = 0; i < statistics.size(); ++i) statistics[i].copy_(kept[i]);
  }
}

}  // namespace msact::policy
