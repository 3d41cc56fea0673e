#include "services/policy/model/position_encoding.h"

namespace msact::policy {
namespace {

using torch::indexing::None;
using torch::indexing::Slice;

constexpr double kPi = 3.14159265358979323846;

}  // namespace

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

}  // namespace msact::policy
