#pragma once
// The fixed position encodings of the transformer's tokens (DETR's position_encoding.py).

#include <cstdint>

#include <torch/torch.h>

namespace msact::policy {

/// DETR's 2D sine position embedding (normalised, scale 2*pi, temperature 10000) of an
/// (height x width) feature map: (1, dim, height, width), first dim/2 channels from y, rest x.
torch::Tensor SinePositionEmbedding2d(int64_t height, int64_t width, int64_t dim,
                                      const torch::Device& device);

/// ACT's 1D sinusoid table: (num_positions, dim).
torch::Tensor SinusoidTable(int64_t num_positions, int64_t dim);

}  // namespace msact::policy
