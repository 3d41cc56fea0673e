#include "services/policy/model/image_ops.h"

#include <vector>

namespace msact::policy {
namespace {

namespace F = torch::nn::functional;

}  // namespace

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

}  // namespace msact::policy
