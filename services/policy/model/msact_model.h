#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "services/policy/model/backbone.h"
#include "services/policy/model/image_ops.h"
#include "services/policy/model/model_config.h"
#include "services/policy/model/spatial_attention.h"

namespace msact::policy {

/// Observation of one batch. Images per camera in ModelConfig::camera_names order, each
/// (B, 3, H, W) at the config's full resolution, uint8 0..255 or float in [0, 1] (RGB, not yet
/// ImageNet-normalised). qpos (B, J) float, already normalised with the dataset's NormStats.
struct ModelInput {
  torch::Tensor qpos;
  std::vector<torch::Tensor> images;
};

/// Training targets of one batch: actions (B, K, J) normalised; is_pad (B, K) bool, true where
/// the chunk runs past the episode's end; future_frames per attention camera (in
/// attention_camera_names order) (B, K, 3, h, w) at the attention resolution, uint8 or float in
/// [0, 1], frames t .. t+K-1 (any content where is_pad). Empty for kAct.
struct TrainingTargets {
  torch::Tensor actions;
  torch::Tensor is_pad;
  std::vector<torch::Tensor> future_frames;
};

/// Forward result. actions (B, K, J) normalised. Per attention camera: current_points (B, N, 2)
/// extracted from the input frame, future_points (B, K, N, 2) predicted by the decoder, both
/// (x, y) in [0, 1]. mu / logvar (B, latent_dim) only when the CVAE encoder ran (training).
/// modality_intensity (B, M), in eval mode only: the last decoder layer's cross-attention
/// weights, averaged over heads and the K queries, summed over each modality's encoder tokens
/// and divided by their number (the paper's I_m), modalities as ModalityNames orders them.
struct ModelOutput {
  torch::Tensor actions;
  std::vector<torch::Tensor> current_points;
  std::vector<torch::Tensor> future_points;
  torch::Tensor mu, logvar;
  torch::Tensor modality_intensity;
  std::vector<int64_t> modality_token_counts;  ///< |T_m| of each, with modality_intensity
  /// With recompute_attention_targets, in training only: per attention camera the L_att targets
  /// (B, K', N, 2), extracted before everything else and without their graph, as leaves that
  /// collect L_att's gradient for Backward to carry into the attention modules.
  std::vector<torch::Tensor> attention_targets;
};

/// The encoder's token groups, in token order: "latent", "joints", "points" (variants with
/// attention points), "camera".
std::vector<std::string> ModalityNames(const ModelConfig& config);
/// The number of tokens of each group, for a backbone feature map of `feature_tokens` (h x w)
/// per camera.
std::vector<int64_t> ModalityTokenCounts(const ModelConfig& config, int64_t feature_tokens);

/// The future steps L_att uses, of a per-step tensor (B, K, ...): every
/// config.attention_target_stride-th along dim 1, (B, ceil(K / stride), ...).
torch::Tensor AttentionTargetSteps(const ModelConfig& config, const torch::Tensor& per_step);

/// Scalar loss tensors (each 0-dim): total = reconstruction + kl_weight * kl +
/// attention_loss_weight * attention. attention is 0 for kAct.
struct LossTerms {
  torch::Tensor total, reconstruction, kl, attention;
};

/// The MSACT policy network with ACT and SA as variants of one implementation (ModelConfig).
///
/// Encoder tokens: [latent z, robot state, N points per attention camera (Linear(2, D) +
/// sinusoid position embedding), every camera's ResNet18 feature map (1x1 projection to D, 2D
/// sine embedding)]; DETR post-norm encoder/decoder, K learned queries; output from the last
/// decoder layer (after the decoder's LayerNorm). Heads: Linear(D, J) actions and, per attention
/// camera, Linear(D, 2N) points. The ResNet18 is shared by all cameras (as in ACT).
/// CVAE encoder over [CLS, state, action chunk] with key padding mask where is_pad; at inference
/// (no targets, or eval mode) z = 0.
///
/// Not thread-safe (torch modules): one caller at a time. Construction @throws PolicyConfigError.
class MsactModelImpl : public torch::nn::Module {
 public:
  explicit MsactModelImpl(const ModelConfig& config);

  /// With `targets` and in train mode, runs the CVAE encoder on targets->actions (z sampled);
  /// otherwise z = 0. @throws std::invalid_argument on shapes that disagree with the config.
  ModelOutput Forward(const ModelInput& input, const TrainingTargets* targets = nullptr);

  /// Masked L1 reconstruction (mean over non-padded step x joint entries), KL (sum over latent,
  /// mean over batch; 0 without mu), L_att (mean over non-padded step x point x coordinate
  /// entries of every attention camera, at the steps of AttentionTargetSteps) against the points
  /// this model's attention modules extract from targets.future_frames.
  LossTerms ComputeLoss(const ModelOutput& output, const TrainingTargets& targets);

  /// Backpropagates `loss` (of ComputeLoss(output, targets)) into every parameter's gradient.
  /// With output.attention_targets (recompute_attention_targets) in two passes: the whole graph
  /// but the targets', then the targets extracted again with their graph, carrying the gradient
  /// the first pass left on them; the second extraction leaves the running statistics as
  /// Forward's left them.
  void Backward(const LossTerms& loss, const ModelOutput& output, const TrainingTargets& targets);

  /// Points of attention camera `attention_index` for frames (M, 3, H, W) uint8/float [0, 1] at
  /// any resolution (resized for attention here): (M, N, 2).
  torch::Tensor ExtractPoints(int attention_index, const torch::Tensor& frames);

  const ModelConfig& config() const { return config_; }
  ResNet18Backbone& backbone() { return backbone_; }

 private:
  torch::Tensor Normalise(const torch::Tensor& images) const;
  // Whether the loss has an L_att term, i.e. ComputeLoss reads targets.future_frames.
  bool HasAttentionLoss() const;
  // The L_att targets of attention camera a: the points of the future frames at the steps of
  // AttentionTargetSteps, (B, K', N, 2). @throws std::invalid_argument on mis-shaped frames.
  torch::Tensor AttentionTargets(int a, const TrainingTargets& targets);
  torch::Tensor EncodeLatent(const torch::Tensor& qpos, const TrainingTargets& targets,
                             torch::Tensor* mu, torch::Tensor* logvar);

  ModelConfig config_;
  std::vector<int> attention_camera_index_;  // into camera_names
  ResNet18Backbone backbone_{nullptr};
  torch::nn::Conv2d input_proj_{nullptr};
  torch::nn::Linear state_proj_{nullptr};
  torch::nn::Linear latent_out_proj_{nullptr};
  torch::Tensor additional_pos_embed_;  // (2, D) learned, for [latent, state]
  torch::Tensor query_embed_;           // (K, D)
  torch::nn::ModuleList encoder_layers_;
  torch::nn::ModuleList decoder_layers_;
  torch::nn::LayerNorm decoder_norm_{nullptr};
  torch::nn::Linear action_head_{nullptr};
  // CVAE encoder.
  torch::Tensor cls_embed_;  // (1, D)
  torch::nn::Linear cvae_action_proj_{nullptr};
  torch::nn::Linear cvae_state_proj_{nullptr};
  torch::nn::ModuleList cvae_layers_;
  torch::nn::Linear latent_proj_{nullptr};
  // Attention points (empty for kAct).
  torch::nn::ModuleList attention_;
  torch::nn::ModuleList point_projs_;
  torch::nn::ModuleList point_heads_;
};
TORCH_MODULE(MsactModel);

}  // namespace msact::policy
