#include "services/policy/model/transformer.h"

namespace msact::policy {
namespace {

torch::nn::MultiheadAttention MakeAttention(const ModelConfig& c) {
  return torch::nn::MultiheadAttention(
      torch::nn::MultiheadAttentionOptions(c.hidden_dim, c.num_heads).dropout(c.dropout));
}

torch::nn::LayerNorm MakeNorm(const ModelConfig& c) {
  return torch::nn::LayerNorm(torch::nn::LayerNormOptions({c.hidden_dim}));
}

}  // namespace

torch::Tensor NormF32(torch::nn::LayerNorm& norm, const torch::Tensor& x) {
  return norm->forward(x.to(torch::kFloat32));
}

EncoderLayerImpl::EncoderLayerImpl(const ModelConfig& c)
    : self_attn_(register_module("self_attn", MakeAttention(c))),
      linear1_(register_module("linear1", torch::nn::Linear(c.hidden_dim, c.feedforward_dim))),
      linear2_(register_module("linear2", torch::nn::Linear(c.feedforward_dim, c.hidden_dim))),
      norm1_(register_module("norm1", MakeNorm(c))),
      norm2_(register_module("norm2", MakeNorm(c))),
      dropout_(register_module("dropout", torch::nn::Dropout(c.dropout))) {}

torch::Tensor EncoderLayerImpl::forward(const torch::Tensor& src, const torch::Tensor& pos,
                                        const torch::Tensor& key_padding_mask) {
  const torch::Tensor q = src + pos;
  torch::Tensor x = NormF32(
      norm1_, src + dropout_(std::get<0>(self_attn_->forward(q, q, src, key_padding_mask, false))));
  return NormF32(norm2_, x + dropout_(linear2_(dropout_(torch::relu(linear1_(x))))));
}

DecoderLayerImpl::DecoderLayerImpl(const ModelConfig& c)
    : self_attn_(register_module("self_attn", MakeAttention(c))),
      cross_attn_(register_module("multihead_attn", MakeAttention(c))),
      linear1_(register_module("linear1", torch::nn::Linear(c.hidden_dim, c.feedforward_dim))),
      linear2_(register_module("linear2", torch::nn::Linear(c.feedforward_dim, c.hidden_dim))),
      norm1_(register_module("norm1", MakeNorm(c))),
      norm2_(register_module("norm2", MakeNorm(c))),
      norm3_(register_module("norm3", MakeNorm(c))),
      dropout_(register_module("dropout", torch::nn::Dropout(c.dropout))) {}

torch::Tensor DecoderLayerImpl::forward(const torch::Tensor& tgt, const torch::Tensor& memory,
                                        const torch::Tensor& pos, const torch::Tensor& query_pos,
                                        torch::Tensor* cross_weights) {
  const torch::Tensor q = tgt + query_pos;
  torch::Tensor x = NormF32(
      norm1_, tgt + dropout_(std::get<0>(self_attn_->forward(q, q, tgt, torch::Tensor(), false))));
  auto [attended, weights] = cross_attn_->forward(x + query_pos, memory + pos, memory,
                                                  torch::Tensor(), cross_weights != nullptr);
  if (cross_weights != nullptr) *cross_weights = weights;
  x = NormF32(norm2_, x + dropout_(attended));
  return NormF32(norm3_, x + dropout_(linear2_(dropout_(torch::relu(linear1_(x))))));
}

}  // namespace msact::policy
