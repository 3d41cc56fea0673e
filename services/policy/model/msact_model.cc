#include "services/policy/model/msact_model.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include <torch/cuda.h>

namespace msact::policy {
namespace {

namespace F = torch::nn::functional;
using torch::indexing::None;
using torch::indexing::Slice;

constexpr double kPi = 3.14159265358979323846;
constexpr double kFrozenBatchNormEps = 1e-5;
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

// DETR's FrozenBatchNorm2d: batch norm whose statistics and affine parameters are buffers.
class FrozenBatchNorm2dImpl : public torch::nn::Module {
 public:
  explicit FrozenBatchNorm2dImpl(int64_t channels) {
    weight_ = register_buffer("weight", torch::ones({channels}));
    bias_ = register_buffer("bias", torch::zeros({channels}));
    running_mean_ = register_buffer("running_mean", torch::zeros({channels}));
    running_var_ = register_buffer("running_var", torch::ones({channels}));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    const torch::Tensor scale = weight_ * (running_var_ + kFrozenBatchNormEps).rsqrt();
    const torch::Tensor shift = bias_ - running_mean_ * scale;
    return x * scale.view({1, -1, 1, 1}) + shift.view({1, -1, 1, 1});
  }

 private:
  torch::Tensor weight_, bias_, running_mean_, running_var_;
};
TORCH_MODULE(FrozenBatchNorm2d);

torch::nn::Conv2d MakeConv(int64_t in, int64_t out, int64_t kernel, int64_t stride,
                           int64_t padding) {
  torch::nn::Conv2d conv(
      torch::nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(false));
  torch::nn::init::kaiming_normal_(conv->weight, 0.0, torch::kFanOut, torch::kReLU);
  return conv;
}

// torchvision's BasicBlock; names conv1, bn1, conv2, bn2, downsample.{0,1}.
class BasicBlockImpl : public torch::nn::Module {
 public:
  BasicBlockImpl(int64_t in, int64_t out, int64_t stride)
      : conv1_(register_module("conv1", MakeConv(in, out, 3, stride, 1))),
        bn1_(register_module("bn1", FrozenBatchNorm2d(out))),
        conv2_(register_module("conv2", MakeConv(out, out, 3, 1, 1))),
        bn2_(register_module("bn2", FrozenBatchNorm2d(out))) {
    if (stride != 1 || in != out) {
      downsample_ = register_module(
          "downsample",
          torch::nn::Sequential(MakeConv(in, out, 1, stride, 0), FrozenBatchNorm2d(out)));
    }
  }
  torch::Tensor forward(const torch::Tensor& x) {
    torch::Tensor y = torch::relu(bn1_(conv1_(x)));
    y = bn2_(conv2_(y));
    return torch::relu(y + (downsample_.is_empty() ? x : downsample_->forward(x)));
  }

 private:
  torch::nn::Conv2d conv1_;
  FrozenBatchNorm2d bn1_;
  torch::nn::Conv2d conv2_;
  FrozenBatchNorm2d bn2_;
  torch::nn::Sequential downsample_{nullptr};
};
TORCH_MODULE(BasicBlock);

torch::nn::MultiheadAttention MakeAttention(const ModelConfig& c) {
  return torch::nn::MultiheadAttention(
      torch::nn::MultiheadAttentionOptions(c.hidden_dim, c.num_heads).dropout(c.dropout));
}

torch::nn::LayerNorm MakeNorm(const ModelConfig& c) {
  return torch::nn::LayerNorm(torch::nn::LayerNormOptions({c.hidden_dim}));
}

// LayerNorm of float32 `x`: under bf16 autocast the residual sums can arrive in bfloat16, and
// LibTorch 1.13's CPU layer norm needs its input in its weights' type. A no-op in float32.
torch::Tensor Norm(torch::nn::LayerNorm& norm, const torch::Tensor& x) {
  return norm->forward(x.to(torch::kFloat32));
}

// DETR post-norm encoder layer: positions are added to queries and keys of every layer. Member
// names are PyTorch's (self_attn, linear1, norm1, ...), as in ACT's checkpoints.
class EncoderLayerImpl : public torch::nn::Module {
 public:
  explicit EncoderLayerImpl(const ModelConfig& c)
      : self_attn_(register_module("self_attn", MakeAttention(c))),
        linear1_(register_module("linear1", torch::nn::Linear(c.hidden_dim, c.feedforward_dim))),
        linear2_(register_module("linear2", torch::nn::Linear(c.feedforward_dim, c.hidden_dim))),
        norm1_(register_module("norm1", MakeNorm(c))),
        norm2_(register_module("norm2", MakeNorm(c))),
        dropout_(register_module("dropout", torch::nn::Dropout(c.dropout))) {}

  // src (L, B, D), pos (L, 1 or B, D), key_padding_mask (B, L) bool or undefined.
  torch::Tensor forward(const torch::Tensor& src, const torch::Tensor& pos,
                        const torch::Tensor& key_padding_mask) {
    const torch::Tensor q = src + pos;
    torch::Tensor x =
        Norm(norm1_,
             src + dropout_(std::get<0>(self_attn_->forward(q, q, src, key_padding_mask, false))));
    return Norm(norm2_, x + dropout_(linear2_(dropout_(torch::relu(linear1_(x))))));
  }

 private:
  torch::nn::MultiheadAttention self_attn_;
  torch::nn::Linear linear1_, linear2_;
  torch::nn::LayerNorm norm1_, norm2_;
  torch::nn::Dropout dropout_;
};
TORCH_MODULE(EncoderLayer);

// DETR post-norm decoder layer.
class DecoderLayerImpl : public torch::nn::Module {
 public:
  explicit DecoderLayerImpl(const ModelConfig& c)
      : self_attn_(register_module("self_attn", MakeAttention(c))),
        cross_attn_(register_module("multihead_attn", MakeAttention(c))),
        linear1_(register_module("linear1", torch::nn::Linear(c.hidden_dim, c.feedforward_dim))),
        linear2_(register_module("linear2", torch::nn::Linear(c.feedforward_dim, c.hidden_dim))),
        norm1_(register_module("norm1", MakeNorm(c))),
        norm2_(register_module("norm2", MakeNorm(c))),
        norm3_(register_module("norm3", MakeNorm(c))),
        dropout_(register_module("dropout", torch::nn::Dropout(c.dropout))) {}

  // tgt (K, B, D), memory (L, B, D), pos (L, 1, D), query_pos (K, 1, D). With
  // `cross_weights`, also returns the cross-attention weights averaged over heads (B, K, L).
  torch::Tensor forward(const torch::Tensor& tgt, const torch::Tensor& memory,
                        const torch::Tensor& pos, const torch::Tensor& query_pos,
                        torch::Tensor* cross_weights = nullptr) {
    const torch::Tensor q = tgt + query_pos;
    torch::Tensor x =
        Norm(norm1_,
             tgt + dropout_(std::get<0>(self_attn_->forward(q, q, tgt, torch::Tensor(), false))));
    auto [attended, weights] = cross_attn_->forward(x + query_pos, memory + pos, memory,
                                                    torch::Tensor(), cross_weights != nullptr);
    if (cross_weights != nullptr) *cross_weights = weights;
    x = Norm(norm2_, x + dropout_(attended));
    return Norm(norm3_, x + dropout_(linear2_(dropout_(torch::relu(linear1_(x))))));
  }

 private:
  torch::nn::MultiheadAttention self_attn_, cross_attn_;
  torch::nn::Linear linear1_, linear2_;
  torch::nn::LayerNorm norm1_, norm2_, norm3_;
  torch::nn::Dropout dropout_;
};
TORCH_MODULE(DecoderLayer);

torch::nn::Sequential ConvBnRelu(int64_t in, int64_t out, int64_t stride) {
  return torch::nn::Sequential(
      torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1)),
      torch::nn::BatchNorm2d(out), torch::nn::ReLU());
}

// On CPU, torch::nn::Conv2d runs through oneDNN, which spends far longer re-laying-out the few
// channels of the attention module's convolutions (3 to 128, at 120x160) than computing them
// for a few frames: one MSA pass over one frame took 18 ms that way and 3-4 ms through ATen's
// im2col + BLAS convolution. Over the hundreds of frames of the L_att targets it is the other
// way round: ATen's convolution runs its backward frame by frame through small products
// (5.6 s of a 12 s MSA forward + backward over 800 frames), while oneDNN's is batched. So on CPU
// a few frames go through im2col + BLAS and a large batch through oneDNN (same weights, same
// arithmetic up to summation order, differentiable). Elsewhere (CUDA) the module's own forward.
constexpr int64_t kOneDnnMinFrames = 64;

torch::Tensor ForwardSmallConv(torch::nn::Conv2dImpl& conv, const torch::Tensor& x) {
  if (!x.is_cpu() || x.size(0) >= kOneDnnMinFrames) return conv.forward(x);
  const auto& o = conv.options;
  // Every convolution here pads by half its (odd) kernel.
  const int64_t pad_h = (*o.kernel_size())[0] / 2, pad_w = (*o.kernel_size())[1] / 2;
  return at::thnn_conv2d(x, conv.weight, *o.kernel_size(),
                         conv.bias.defined() ? c10::optional<torch::Tensor>(conv.bias)
                                             : c10::optional<torch::Tensor>(),
                         *o.stride(), {pad_h, pad_w});
}

// One MSA/SA stage (a ConvBnRelu Sequential) through ForwardSmallConv.
torch::Tensor ForwardStage(torch::nn::Sequential& stage, const torch::Tensor& x) {
  auto& conv = *std::dynamic_pointer_cast<torch::nn::Conv2dImpl>(stage->ptr(0));
  auto& norm = *std::dynamic_pointer_cast<torch::nn::BatchNorm2dImpl>(stage->ptr(1));
  return torch::relu(norm.forward(ForwardSmallConv(conv, x)));
}

// Masked mean of |a - b| over entries where `valid` (broadcastable to a) is 1.
torch::Tensor MaskedL1(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& valid) {
  const torch::Tensor weight = valid.expand_as(a);
  return ((a - b).abs() * weight).sum() / weight.sum().clamp_min(1.0);
}

}  // namespace

torch::Tensor SoftArgmax2d(const torch::Tensor& maps, double temperature) {
  return ExpectedPixelCoordinates(maps * (1.0 / temperature));
}

torch::Tensor ExpectedPixelCoordinates(const torch::Tensor& logits) {
  TORCH_CHECK(logits.dim() == 4 && logits.size(2) >= 2 && logits.size(3) >= 2,
              "soft-argmax needs (B, C, H, W) maps with H, W >= 2, got ", logits.sizes());
  const int64_t b = logits.size(0), c = logits.size(1), h = logits.size(2), w = logits.size(3);
  // torch::softmax subtracts the maximum before exponentiating: stable at T = 0.001.
  const torch::Tensor prob = torch::softmax(logits.reshape({b, c, h * w}), -1);
  // The expectation as one (B*C, HW) x (HW, 2) product reads the probabilities once, where
  // separate row and column sums read them twice and allocate partial sums.
  const auto options = logits.options();
  const torch::Tensor xs = torch::linspace(0.0, 1.0, w, options).repeat({h});
  const torch::Tensor ys = torch::linspace(0.0, 1.0, h, options).repeat_interleave(w);
  return torch::matmul(prob, torch::stack({xs, ys}, 1));
}

torch::Tensor SinePositionEmbedding2d(int64_t height, int64_t width, int64_t dim,
                                      const torch::Device& device) {
  const int64_t half = dim / 2;
  const auto options = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  constexpr double kEps = 1e-6;
  const torch::Tensor y = torch::arange(1, height + 1, options) / (height + kEps) * (2 * kPi);
  const torch::Tensor x = torch::arange(1, width + 1, options) / (width + kEps) * (2 * kPi);
  const torch::Tensor dim_t =
      torch::pow(10000.0, 2.0 * torch::floor(torch::arange(half, options) / 2.0) / half);
  auto embed = [&](const torch::Tensor& coord) {  // (n) -> (n, half), sin/cos interleaved
    const torch::Tensor a = coord.unsqueeze(1) / dim_t;
    return torch::stack({a.index({Slice(), Slice(0, None, 2)}).sin(),
                         a.index({Slice(), Slice(1, None, 2)}).cos()},
                        2)
        .flatten(1);
  };
  const torch::Tensor pos_y = embed(y).view({height, 1, half}).expand({height, width, half});
  const torch::Tensor pos_x = embed(x).view({1, width, half}).expand({height, width, half});
  return torch::cat({pos_y, pos_x}, 2).permute({2, 0, 1}).unsqueeze(0).contiguous();
}

torch::Tensor SinusoidTable(int64_t num_positions, int64_t dim) {
  const torch::Tensor pos = torch::arange(num_positions, torch::kFloat64).unsqueeze(1);
  const torch::Tensor j = torch::arange(dim, torch::kFloat64);
  const torch::Tensor angle = pos / torch::pow(10000.0, 2.0 * torch::floor(j / 2.0) / dim);
  const torch::Tensor even = (torch::remainder(j, 2) == 0).unsqueeze(0);
  return torch::where(even, angle.sin(), angle.cos()).to(torch::kFloat32);
}

torch::Tensor ToUnitFloat(const torch::Tensor& images) {
  if (images.scalar_type() == torch::kUInt8) return images.to(torch::kFloat32).div_(255.0);
  return images.to(torch::kFloat32);
}

torch::Tensor ResizeImages(const torch::Tensor& images, int64_t height, int64_t width) {
  TORCH_CHECK(images.dim() >= 3 && images.size(-3) == 3, "expected (..., 3, H, W) images, got ",
              images.sizes());
  if (images.size(-2) == height && images.size(-1) == width) return images;
  std::vector<int64_t> out_shape(images.sizes().begin(), images.sizes().end());
  out_shape[out_shape.size() - 2] = height;
  out_shape[out_shape.size() - 1] = width;
  const torch::Tensor flat =
      images.reshape({-1, 3, images.size(-2), images.size(-1)}).to(torch::kFloat32);
  torch::Tensor resized;
  if (height <= images.size(-2) && width <= images.size(-1)) {
    resized = F::adaptive_avg_pool2d(flat, F::AdaptiveAvgPool2dFuncOptions({height, width}));
  } else {
    resized = F::interpolate(flat, F::InterpolateFuncOptions()
                                       .size(std::vector<int64_t>{height, width})
                                       .mode(torch::kBilinear)
                                       .align_corners(false));
  }
  if (images.scalar_type() == torch::kUInt8) {
    resized = resized.round_().clamp_(0, 255).to(torch::kUInt8);
  }
  return resized.view(out_shape);
}

torch::Tensor ResizeForAttention(const torch::Tensor& images, const ModelConfig& config) {
  return ResizeImages(images, config.attention_image_height_px, config.attention_image_width_px);
}

ResNet18BackboneImpl::ResNet18BackboneImpl(int base_channels) : base_channels_(base_channels) {
  const int64_t c = base_channels;
  conv1_ = register_module("conv1", MakeConv(3, c, 7, 2, 3));
  bn1_ = torch::nn::AnyModule(register_module("bn1", FrozenBatchNorm2d(c)));
  int64_t in = c;
  for (int i = 0; i < 4; ++i) {
    const int64_t out = c << i;
    layers_[i] = register_module(
        "layer" + std::to_string(i + 1),
        torch::nn::Sequential(BasicBlock(in, out, i == 0 ? 1 : 2), BasicBlock(out, out, 1)));
    in = out;
  }
  // ACT trains layer2..4 of the backbone and keeps the stem and layer1 fixed.
  for (auto& p : conv1_->parameters()) p.requires_grad_(false);
  for (auto& p : layers_[0]->parameters()) p.requires_grad_(false);
}

torch::Tensor ResNet18BackboneImpl::forward(const torch::Tensor& images) {
  torch::Tensor x = torch::relu(bn1_.forward(conv1_(images)));
  x = F::max_pool2d(x, F::MaxPool2dFuncOptions(3).stride(2).padding(1));
  for (auto& layer : layers_) x = layer->forward(x);
  return x;
}

SpatialAttentionImpl::SpatialAttentionImpl(const ModelConfig& c)
    : variant_(c.variant), temperature_(c.softmax_temperature), query_resize_(c.query_resize) {
  if (variant_ == Variant::kAct) {
    throw PolicyConfigError("SpatialAttention needs variant sa or msact");
  }
  int64_t in = 3;
  for (int s = 0; s < 3; ++s) {
    const int64_t out = c.attention_stage_channels[s];
    stages_.push_back(register_module("stage" + std::to_string(s + 1),
                                      ConvBnRelu(in, out, c.attention_stage_stride)));
    // MSA projects every stage to a Query; SA uses the last stage only.
    if (variant_ == Variant::kMsact || s == 2) {
      query_projs_.push_back(
          register_module("query_proj" + std::to_string(s + 1),
                          torch::nn::Conv2d(torch::nn::Conv2dOptions(out, c.num_points, 1))));
    }
    in = out;
  }
  if (variant_ == Variant::kMsact) {
    key_proj_ = register_module("key_proj",
                                torch::nn::Conv2d(torch::nn::Conv2dOptions(3, c.num_points, 1)));
  }
  fuse_norm_ = register_module("fuse_norm", torch::nn::BatchNorm2d(c.num_points));
}

torch::Tensor SpatialAttentionImpl::PreNormMap(const torch::Tensor& images) {
  std::vector<torch::Tensor> stage_out;
  // oneDNN (large batches, see ForwardSmallConv) works in channels-last natively; given
  // channels-first it reorders every input and gradient.
  const torch::Tensor input = images.is_cpu() && images.size(0) >= kOneDnnMinFrames
                                  ? images.contiguous(at::MemoryFormat::ChannelsLast)
                                  : images;
  torch::Tensor x = input;
  for (auto& stage : stages_) {
    x = ForwardStage(stage, x);
    stage_out.push_back(x);
  }
  if (variant_ == Variant::kSa) return ForwardSmallConv(*query_projs_[0], stage_out.back());

  // mean_s(Query_s * Key) / sqrt(HW) = Key * (sum_s Query_s) * scale: the same map with one
  // full-resolution product instead of three, and fewer full-resolution tensors kept for the
  // backward pass (the L_att targets run this over B x K frames).
  const int64_t h = images.size(2), w = images.size(3);
  torch::Tensor query_sum;
  for (size_t s = 0; s < stage_out.size(); ++s) {
    torch::Tensor query = ForwardSmallConv(*query_projs_[s], stage_out[s]);
    if (query.size(2) != h || query.size(3) != w) {
      auto options = F::InterpolateFuncOptions().size(std::vector<int64_t>{h, w});
      if (query_resize_ == QueryResize::kBilinear) {
        options.mode(torch::kBilinear).align_corners(true);
      } else {
        options.mode(torch::kNearest);
      }
      query = F::interpolate(query, options);
    }
    query_sum = s == 0 ? query : query_sum + query;
  }
  const double scale = 1.0 / (static_cast<double>(stage_out.size()) * std::sqrt(h * w));
  return ForwardSmallConv(*key_proj_, input) * query_sum.mul_(scale);
}

torch::Tensor SpatialAttentionImpl::FusedMap(const torch::Tensor& images) {
  return fuse_norm_(PreNormMap(images));
}

torch::Tensor SpatialAttentionImpl::forward(const torch::Tensor& images) {
  // BatchNorm2d then the soft-argmax's division by T, with 1/T folded into the normalisation's
  // affine weight and bias: the same values and gradients, one full-resolution pass less.
  torch::nn::BatchNorm2dImpl& norm = *fuse_norm_;
  if (norm.is_training()) norm.num_batches_tracked += 1;
  const double inverse_t = 1.0 / temperature_;
  const torch::Tensor logits =
      F::batch_norm(PreNormMap(images), norm.running_mean, norm.running_var,
                    F::BatchNormFuncOptions()
                        .weight(norm.weight * inverse_t)
                        .bias(norm.bias * inverse_t)
                        .training(norm.is_training())
                        .momentum(norm.options.momentum())
                        .eps(norm.options.eps()));
  return ExpectedPixelCoordinates(logits);
}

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
  hs = Norm(decoder_norm_, hs).transpose(0, 1);  // (B, K, D), the last decoder layer's output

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

LossTerms MsactModelImpl::ComputeLoss(const ModelOutput& output, const TrainingTargets& targets) {
  const ModelConfig& c = config_;
  const torch::Tensor valid = (~targets.is_pad).to(torch::kFloat32);  // (B, K)
  const int64_t b = valid.size(0), k = valid.size(1);
  LossTerms loss;
  loss.reconstruction = MaskedL1(output.actions, targets.actions, valid.unsqueeze(-1));
  loss.kl =
      output.mu.defined()
          ? (-0.5 * (1 + output.logvar - output.mu.pow(2) - output.logvar.exp())).sum(1).mean()
          : torch::zeros({}, valid.options());
  loss.attention = torch::zeros({}, valid.options());
  // Without L_att (weight 0) the points of the K future frames are not extracted at all: they
  // are most of a step's cost and would only be multiplied by 0.
  if (c.num_attention_cameras() > 0 && c.attention_loss_weight > 0) {
    Check(static_cast<int>(targets.future_frames.size()) == c.num_attention_cameras(),
          "expected future frames for " + std::to_string(c.num_attention_cameras()) +
              " attention cameras");
    std::vector<torch::Tensor> per_camera;
    for (int a = 0; a < c.num_attention_cameras(); ++a) {
      const torch::Tensor& frames = targets.future_frames[a];
      Check(frames.dim() == 5 && frames.size(0) == b && frames.size(1) == k && frames.size(2) == 3,
            "future frames must be (B, K, 3, h, w), got " + ShapeOf(frames));
      const auto flat = frames.reshape({b * k, 3, frames.size(3), frames.size(4)});
      torch::Tensor target;
      if (c.detach_attention_targets) {
        torch::NoGradGuard no_grad;
        target = ExtractPoints(a, flat);
      } else {
        target = ExtractPoints(a, flat);
      }
      target = target.view({b, k, c.num_points, 2});
      per_camera.push_back(MaskedL1(output.future_points[a], target, valid.view({b, k, 1, 1})));
    }
    loss.attention = torch::stack(per_camera).mean();
  }
  loss.total =
      loss.reconstruction + c.kl_weight * loss.kl + c.attention_loss_weight * loss.attention;
  return loss;
}

std::unique_ptr<torch::optim::AdamW> MakeOptimizer(MsactModel& model, const LearningRates& lr,
                                                   double weight_decay) {
  std::vector<torch::Tensor> rest, backbone, attention;
  for (auto& item : model->named_parameters()) {
    if (!item.value().requires_grad()) continue;
    const std::string& name = item.key();
    if (name.rfind("backbone.", 0) == 0) {
      backbone.push_back(item.value());
    } else if (name.rfind("attention.", 0) == 0) {
      attention.push_back(item.value());
    } else {
      rest.push_back(item.value());
    }
  }
  using torch::optim::AdamWOptions;
  const auto options = [&](double rate) {
    return std::make_unique<AdamWOptions>(AdamWOptions(rate).weight_decay(weight_decay));
  };
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(rest, options(lr.main));
  groups.emplace_back(backbone, options(lr.backbone));
  if (!attention.empty()) groups.emplace_back(attention, options(lr.attention));
  return std::make_unique<torch::optim::AdamW>(std::move(groups),
                                               AdamWOptions(lr.main).weight_decay(weight_decay));
}

LossValues ToValues(const LossTerms& terms) {
  return {terms.total.item<double>(), terms.reconstruction.item<double>(), terms.kl.item<double>(),
          terms.attention.item<double>()};
}

LossValues TrainStep(MsactModel& model, torch::optim::Optimizer& optimizer, const ModelInput& input,
                     const TrainingTargets& targets, StepTimings* timings) {
  const bool cuda = input.qpos.is_cuda();
  auto start = std::chrono::steady_clock::now();
  auto lap_ms = [&] {
    if (cuda) torch::cuda::synchronize();
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - start).count();
    start = now;
    return ms;
  };
  optimizer.zero_grad();
  const double zero_ms = timings ? lap_ms() : 0;
  const ModelOutput output = model->Forward(input, &targets);
  const LossTerms loss = model->ComputeLoss(output, targets);
  if (timings) timings->forward_ms = lap_ms();
  loss.total.backward();
  if (timings) timings->backward_ms = lap_ms();
  optimizer.step();
  if (timings) timings->optimizer_ms = zero_ms + lap_ms();
  return ToValues(loss);
}

}  // namespace msact::policy
