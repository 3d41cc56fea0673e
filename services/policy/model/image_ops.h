#pragma once
// Image tensors as the model takes them: unit floats, resized to the model's resolutions.

#include <cstdint>

#include <torch/torch.h>

#include "services/policy/model/model_config.h"

namespace msact::policy {

/// Converts uint8 images in 0..255 to float in [0, 1]; float input is returned unchanged.
torch::Tensor ToUnitFloat(const torch::Tensor& images);

/// Resizes (..., 3, H, W) images to height x width: area averaging (adaptive average pooling)
/// when shrinking, bilinear when enlarging; dtype kept (uint8 is rounded). Training resizes
/// stored frames to the model's resolution with this; a server should do the same.
torch::Tensor ResizeImages(const torch::Tensor& images, int64_t height, int64_t width);

/// ResizeImages to the attention resolution of `config`. The data pipeline caches the L_att
/// future frames through this same function, so they are resized as the current frame is.
torch::Tensor ResizeForAttention(const torch::Tensor& images, const ModelConfig& config);

}  // namespace msact::policy
