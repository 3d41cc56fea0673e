#include "services/policy/model/spatial_attention.h"

#include <cmath>
#include <vector>

namespace msact::policy {
namespace {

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

// Under autocast the convolutions' outputs are bfloat16 (or float16), and every operation after
// them would run in it too. The attention map goes back to float32 before its resizing,
// normalisation and soft-argmax: at T = 0.001 the logits span thousands, where bfloat16 rounds
// to steps of 8 to 16, so pixels closer than a step tie and the next step is a factor of e^8 to
// e^16 after the softmax: the points would move with the rounding. On CPU float32 is also the
// faster type there (LibTorch 1.13's bfloat16 resampling and elementwise kernels are several
// times slower).
const c10::DispatchKeySet kAutocastKeys({c10::DispatchKey::AutocastCPU,
                                         c10::DispatchKey::AutocastCUDA});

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

}  // namespace

torch::Tensor SoftArgmax2d(const torch::Tensor& maps, double temperature) {
  return ExpectedPixelCoordinates(maps * (1.0 / temperature));
}

torch::Tensor ExpectedPixelCoordinates(const torch::Tensor& logits) {
  // Autocast would run the expectation's product in bfloat16, i.e. points to 3 significant
  // digits (0.3 px at 80 px).
  const c10::impl::ExcludeDispatchKeyGuard no_autocast(kAutocastKeys);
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

AttentionMapFactors SpatialAttentionImpl::Factors(const torch::Tensor& images) {
  // oneDNN (large batches, see ForwardSmallConv) works in channels-last natively; given
  // channels-first it reorders every input and gradient.
  const torch::Tensor input = images.is_cpu() && images.size(0) >= kOneDnnMinFrames
                                  ? images.contiguous(at::MemoryFormat::ChannelsLast)
                                  : images;
  AttentionMapFactors factors;
  factors.resize = query_resize_;
  torch::Tensor x = input;
  for (size_t s = 0; s < stages_.size(); ++s) {
    x = ForwardStage(stages_[s], x);
    // Each query right after its stage: autograd runs the latest-made operation first, so the
    // backward pass then finishes a stage (its query's gradient and the next stage's, summed)
    // before it starts the one before, and holds the activation gradients of one stage at a
    // time, not of all three at once (MSACT's pass over 800 frames of 120x160 in fp32 peaked
    // 293 MiB lower, at 2,520 MiB).
    if (variant_ == Variant::kMsact || s + 1 == stages_.size()) {
      factors.queries.push_back(
          ForwardSmallConv(*query_projs_[factors.queries.size()], x).to(torch::kFloat32));
    }
  }
  if (variant_ == Variant::kSa) return factors;
  // The key's 1x1 convolution is computed inside the map (attention_map.h): never stored.
  factors.key_input = input.to(torch::kFloat32);
  factors.key_weight = key_proj_->weight;
  factors.key_bias = key_proj_->bias;
  factors.scale = 1.0 / (static_cast<double>(stages_.size()) *
                         std::sqrt(static_cast<double>(images.size(2) * images.size(3))));
  return factors;
}

torch::Tensor SpatialAttentionImpl::FusedMap(const torch::Tensor& images) {
  const c10::impl::ExcludeDispatchKeyGuard no_autocast(kAutocastKeys);
  return fuse_norm_(ComposeAttentionMap(Factors(images)));
}

torch::Tensor SpatialAttentionImpl::forward(const torch::Tensor& images) {
  torch::nn::BatchNorm2dImpl& norm = *fuse_norm_;
  if (norm.is_training()) norm.num_batches_tracked += 1;
  const AttentionMapFactors factors = Factors(images);
  const c10::impl::ExcludeDispatchKeyGuard no_autocast(kAutocastKeys);
  const AttentionMapNorm map_norm{norm.weight,        norm.bias,
                                  norm.running_mean,  norm.running_var,
                                  norm.is_training(), norm.options.momentum().value(),
                                  norm.options.eps(), temperature_};
  // On CPU one kernel per frame and channel (see FusedAttentionPoints: over the L_att targets'
  // hundreds of frames the composed ops spent most of the module's time in memory traffic).
  return images.is_cpu() ? FusedAttentionPoints(factors, map_norm)
                         : ComposedAttentionPoints(factors, map_norm);
}

}  // namespace msact::policy
