#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "services/policy/model/model_config.h"

namespace msact::policy {

/// Soft-argmax of each channel of `maps` (B, C, H, W), H, W >= 2: softmax over the H*W pixels of
/// maps / temperature (max-subtracted, so stable in float32 for any temperature), then the
/// expected grid coordinate. Returns (B, C, 2) as (x, y) = (w / (W-1), h / (H-1)) in [0, 1],
/// x to the right, y down. Differentiable.
torch::Tensor SoftArgmax2d(const torch::Tensor& maps, double temperature);

/// SoftArgmax2d at temperature 1, i.e. of logits already divided by T: (B, C, H, W) -> (B, C, 2).
torch::Tensor ExpectedPixelCoordinates(const torch::Tensor& logits);

/// DETR's 2D sine position embedding (normalised, scale 2*pi, temperature 10000) of an
/// (height x width) feature map: (1, dim, height, width), first dim/2 channels from y, rest x.
torch::Tensor SinePositionEmbedding2d(int64_t height, int64_t width, int64_t dim,
                                      const torch::Device& device);

/// ACT's 1D sinusoid table: (num_positions, dim).
torch::Tensor SinusoidTable(int64_t num_positions, int64_t dim);

/// Converts uint8 images in 0..255 to float in [0, 1]; float input is returned unchanged.
torch::Tensor ToUnitFloat(const torch::Tensor& images);

/// Resizes (..., 3, H, W) images to height x width: area averaging (adaptive average pooling)
/// when shrinking, bilinear when enlarging; dtype kept (uint8 is rounded). Training resizes
/// stored frames to the model's resolution with this; a server should do the same.
torch::Tensor ResizeImages(const torch::Tensor& images, int64_t height, int64_t width);

/// ResizeImages to the attention resolution of `config`. The data pipeline caches the L_att
/// future frames through this same function, so they are resized as the current frame is.
torch::Tensor ResizeForAttention(const torch::Tensor& images, const ModelConfig& config);

/// torchvision's ResNet18 up to layer4 (stride 32) with DETR's frozen batch norm (buffers
/// weight, bias, running_mean, running_var; no num_batches_tracked). Parameter names match
/// torchvision's state dict ("conv1.weight", "layer2.0.downsample.1.running_var", ...), so
/// LoadResnet18Weights maps one onto it. As in ACT, conv1 and layer1 are frozen
/// (requires_grad false), layer2..4 train. Input (B, 3, H, W) ImageNet-normalised;
/// output (B, 8 * base_channels, ceil(H/32), ceil(W/32)).
class ResNet18BackboneImpl : public torch::nn::Module {
 public:
  explicit ResNet18BackboneImpl(int base_channels);
  torch::Tensor forward(const torch::Tensor& images);
  int num_channels() const { return 8 * base_channels_; }

 private:
  int base_channels_;
  torch::nn::Conv2d conv1_{nullptr};
  torch::nn::AnyModule bn1_;
  torch::nn::Sequential layers_[4];
};
TORCH_MODULE(ResNet18Backbone);

/// One attention-point extractor (one per attention camera; the same instance also extracts the
/// L_att targets from the future frames, i.e. weights are shared between the two uses).
///
/// kMsact (the paper's MSA): Key = 1x1 conv of the RGB input to N channels at the input's
/// (attention) resolution H x W. Three stages of 3x3 Conv(stride s) + BatchNorm + ReLU; each
/// stage's output projected by a 1x1 conv to N channels is that stage's Query, resized to H x W
/// (QueryResize). Per stage map = Query * Key / sqrt(H * W) (per channel, per pixel);
/// fused = BatchNorm2d(mean of the 3 maps); points = SoftArgmax2d(fused, T).
/// kSa (Ichiwara et al.): the same CNN, fused = BatchNorm2d(1x1 conv of the last stage) at the
/// last stage's resolution, points = SoftArgmax2d(fused, T). No key, no multistage fusion.
/// Input (B, 3, H, W) ImageNet-normalised; output (B, N, 2) (x, y) in [0, 1].
class SpatialAttentionImpl : public torch::nn::Module {
 public:
  explicit SpatialAttentionImpl(const ModelConfig& config);
  torch::Tensor forward(const torch::Tensor& images);
  /// The fused map before the softmax: (B, N, h, w).
  torch::Tensor FusedMap(const torch::Tensor& images);

 private:
  torch::Tensor PreNormMap(const torch::Tensor& images);  // FusedMap before the BatchNorm2d
  Variant variant_;
  double temperature_;
  QueryResize query_resize_;
  torch::nn::Conv2d key_proj_{nullptr};
  std::vector<torch::nn::Sequential> stages_;
  std::vector<torch::nn::Conv2d> query_projs_;
  torch::nn::BatchNorm2d fuse_norm_{nullptr};
};
TORCH_MODULE(SpatialAttention);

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
};

/// The encoder's token groups, in token order: "latent", "joints", "points" (variants with
/// attention points), "camera".
std::vector<std::string> ModalityNames(const ModelConfig& config);
/// The number of tokens of each group, for a backbone feature map of `feature_tokens` (h x w)
/// per camera.
std::vector<int64_t> ModalityTokenCounts(const ModelConfig& config, int64_t feature_tokens);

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
  /// entries of every attention camera) against the points this model's attention modules
  /// extract from targets.future_frames.
  LossTerms ComputeLoss(const ModelOutput& output, const TrainingTargets& targets);

  /// Points of attention camera `attention_index` for frames (M, 3, H, W) uint8/float [0, 1] at
  /// any resolution (resized for attention here): (M, N, 2).
  torch::Tensor ExtractPoints(int attention_index, const torch::Tensor& frames);

  const ModelConfig& config() const { return config_; }
  ResNet18Backbone& backbone() { return backbone_; }

 private:
  torch::Tensor Normalise(const torch::Tensor& images) const;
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

/// Learning rates of MakeOptimizer's parameter groups. The paper trains everything at 1e-5.
struct LearningRates {
  double main = 1e-5;      ///< transformer, CVAE encoder, projections and heads
  double backbone = 1e-5;  ///< ResNet18 layer2..4
  /// The attention-point modules. Their soft-argmax at T = 0.001 passes gradient through a few
  /// near-tied pixels only; Adam scales those small, noisy gradients up to full-size steps, so at
  /// a high learning rate the points random-walk off what they found. On the synthetic scene at
  /// main = 1e-3 the points held on the object with attention = 1e-4 and were lost with 1e-3.
  double attention = 1e-5;
};

/// AdamW over the trainable parameters in three groups, in this order: the rest (main), the
/// backbone's, and the attention modules' (that group only when the variant has any).
std::unique_ptr<torch::optim::AdamW> MakeOptimizer(MsactModel& model, const LearningRates& lr,
                                                   double weight_decay);

/// Plain values of one step's losses (for logs and CSV).
struct LossValues {
  double total = 0, reconstruction = 0, kl = 0, attention = 0;
};
LossValues ToValues(const LossTerms& terms);

/// Wall time of TrainStep's phases [ms]: forward (with the loss), backward, optimizer step
/// (with zero grad). On CUDA each phase ends with a device synchronisation.
struct StepTimings {
  double forward_ms = 0, backward_ms = 0, optimizer_ms = 0;
};

/// One optimisation step: zero grad, forward with targets, loss, backward, step. The model must
/// be in train mode. With `timings`, records the time of each phase there.
LossValues TrainStep(MsactModel& model, torch::optim::Optimizer& optimizer, const ModelInput& input,
                     const TrainingTargets& targets, StepTimings* timings = nullptr);

}  // namespace msact::policy
