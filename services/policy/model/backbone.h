#pragma once
// The image feature extractor shared by all cameras (DETR's backbone.py).

#include <torch/torch.h>

namespace msact::policy {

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

}  // namespace msact::policy
