#pragma once
// The transformer layers of the policy's encoder, decoder and CVAE encoder (DETR's
// transformer.py).

#include <torch/torch.h>

#include "services/policy/model/model_config.h"

namespace msact::policy {

/// LayerNorm of `x` in float32: under bf16 autocast the residual sums can arrive in bfloat16,
/// and LibTorch 1.13's CPU layer norm needs its input in its weights' type. A no-op in float32.
torch::Tensor NormF32(torch::nn::LayerNorm& norm, const torch::Tensor& x);

/// DETR's post-norm transformer encoder layer: positions are added to queries and keys of every
/// layer. Member names are PyTorch's (self_attn, linear1, norm1, ...), as in ACT's checkpoints.
/// Sizes from ModelConfig: hidden_dim D, num_heads, feedforward_dim, dropout.
class EncoderLayerImpl : public torch::nn::Module {
 public:
  explicit EncoderLayerImpl(const ModelConfig& c);
  /// src (L, B, D), pos (L, 1 or B, D), key_padding_mask (B, L) bool (true: ignored) or
  /// undefined. Returns (L, B, D).
  torch::Tensor forward(const torch::Tensor& src, const torch::Tensor& pos,
                        const torch::Tensor& key_padding_mask);

 private:
  torch::nn::MultiheadAttention self_attn_;
  torch::nn::Linear linear1_, linear2_;
  torch::nn::LayerNorm norm1_, norm2_;
  torch::nn::Dropout dropout_;
};
TORCH_MODULE(EncoderLayer);

/// DETR's post-norm transformer decoder layer (self-attention, cross-attention
/// "multihead_attn", feed-forward).
class DecoderLayerImpl : public torch::nn::Module {
 public:
  explicit DecoderLayerImpl(const ModelConfig& c);
  /// tgt (K, B, D), memory (L, B, D), pos (L, 1, D), query_pos (K, 1, D). Returns (K, B, D);
  /// with `cross_weights`, also the cross-attention weights averaged over heads (B, K, L).
  torch::Tensor forward(const torch::Tensor& tgt, const torch::Tensor& memory,
                        const torch::Tensor& pos, const torch::Tensor& query_pos,
                        torch::Tensor* cross_weights = nullptr);

 private:
  torch::nn::MultiheadAttention self_attn_, cross_attn_;
  torch::nn::Linear linear1_, linear2_;
  torch::nn::LayerNorm norm1_, norm2_, norm3_;
  torch::nn::Dropout dropout_;
};
TORCH_MODULE(DecoderLayer);

}  // namespace msact::policy
