#include "services/policy/model/backbone.h"

namespace msact::policy {
namespace {

namespace F = torch::nn::functional;

constexpr double kFrozenBatchNormEps = 1e-5;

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

}  // namespace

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

}  // namespace msact::policy
