#pragma once
// The fused attention map of the SA and MSA modules, from its factors to the attention points:
// once as a composition of ATen ops (any device; the reference), once as one CPU kernel.

#include <torch/torch.h>

#include <vector>

#include "services/policy/model/model_config.h"

namespace msact::policy {

/// What the fused map of one SpatialAttention pass is made of:
/// map = scale * key * sum_s Resize(queries[s]) at the key's resolution (MSA), or
/// map = scale * queries[0] at its own resolution (SA: no key, one query).
/// MSA's key is the 1x1 convolution key = key_weight * key_input + key_bias, given by its input
/// and weights: the fused kernel computes it where the map needs it, so that no (N, C, H, W)
/// key, nor its gradient, is ever allocated (the input is kept by the first stage anyway).
/// All float32; C = number of points.
struct AttentionMapFactors {
  torch::Tensor key_input;             ///< (N, I, H, W), I <= 4, any layout; undefined for SA
  torch::Tensor key_weight;            ///< (C, I, 1, 1)
  torch::Tensor key_bias;              ///< (C)
  std::vector<torch::Tensor> queries;  ///< (N, C, h_s, w_s), h_s <= H, w_s <= W; 1 to 3
  QueryResize resize = QueryResize::kBilinear;
  double scale = 1.0;

  bool has_key() const { return key_input.defined(); }
};

/// The key of `factors` (has_key()) by ATen's convolution: (N, C, H, W).
torch::Tensor ComposeAttentionKey(const AttentionMapFactors& factors);

/// The BatchNorm2d that normalises the map, and the softmax temperature T its output is divided
/// by before the soft-argmax: logits = BatchNorm(map) / T.
struct AttentionMapNorm {
  torch::Tensor weight, bias;               ///< (C), trainable
  torch::Tensor running_mean, running_var;  ///< (C), updated in place when training
  bool training = true;                     ///< batch statistics (and update) or running ones
  double momentum = 0.1;
  double eps = 1e-5;
  double temperature = 1.0;
};

/// The map, composed of ATen ops: (N, C, H, W) float32, before the normalisation.
torch::Tensor ComposeAttentionMap(const AttentionMapFactors& factors);

/// ExpectedPixelCoordinates(BatchNorm(ComposeAttentionMap(factors)) / T), by ATen ops, on any
/// device: (N, C, 2) as (x, y) in [0, 1]. Differentiable.
torch::Tensor ComposedAttentionPoints(const AttentionMapFactors& factors,
                                      const AttentionMapNorm& norm);

/// The same points and gradients (to float32 rounding) in one CPU kernel: every frame and
/// channel is resampled, multiplied, normalised and soft-argmaxed in a buffer the size of one
/// map, and the backward pass recomputes them from the factors. So no full-resolution tensor is
/// allocated besides the gradients (of the key's input only where it requires one), and none is
/// kept for the backward but the factors (which the convolutions that made them keep anyway).
/// Differentiable in the factors' tensors and the norm's weight and bias; updates the running
/// statistics as BatchNorm2d does. CPU only.
torch::Tensor FusedAttentionPoints(const AttentionMapFactors& factors,
                                   const AttentionMapNorm& norm);

}  // namespace msact::policy
