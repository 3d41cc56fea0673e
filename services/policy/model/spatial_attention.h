#pragma once
// The attention-point extractor of the SA and MSA variants, and the soft-argmax it ends in.

#include <torch/torch.h>

#include "services/policy/model/attention_map.h"
#include "services/policy/model/model_config.h"

namespace msact::policy {

/// Soft-argmax of each channel of `maps` (B, C, H, W), H, W >= 2: softmax over the H*W pixels of
/// maps / temperature (max-subtracted, so stable in float32 for any temperature), then the
/// expected grid coordinate. Returns (B, C, 2) as (x, y) = (w / (W-1), h / (H-1)) in [0, 1],
/// x to the right, y down. Differentiable.
torch::Tensor SoftArgmax2d(const torch::Tensor& maps, double temperature);

/// SoftArgmax2d at temperature 1, i.e. of logits already divided by T: (B, C, H, W) -> (B, C, 2).
torch::Tensor ExpectedPixelCoordinates(const torch::Tensor& logits);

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
  // The stages, queries and key of `images`: the fused map's factors.
  AttentionMapFactors Factors(const torch::Tensor& images);
  Variant variant_;
  double temperature_;
  QueryResize query_resize_;
  torch::nn::Conv2d key_proj_{nullptr};
  std::vector<torch::nn::Sequential> stages_;
  std::vector<torch::nn::Conv2d> query_projs_;
  torch::nn::BatchNorm2d fuse_norm_{nullptr};
};
TORCH_MODULE(SpatialAttention);

}  // namespace msact::policy
