#include "services/policy/model/mac_counter.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <stdexcept>

namespace msact::policy {
namespace {

TEST(MacCounterTest, CountsConvolutionsByTheirOutputAndWeights) {
  const torch::Tensor x = torch::randn({2, 3, 8, 10});
  const torch::Tensor w = torch::randn({4, 3, 3, 3});
  {
    const MacCounter counter;
    torch::conv2d(x, w, {}, 1, 1);  // (2, 4, 8, 10) outputs, 27 products each
    EXPECT_EQ(counter.macs(), 2 * 4 * 8 * 10 * 27);
  }
  {
    const MacCounter counter;
    at::thnn_conv2d(x, w, {3, 3}, {}, {2, 2}, {1, 1});  // (2, 4, 4, 5)
    EXPECT_EQ(counter.macs(), 2 * 4 * 4 * 5 * 27);
  }
}

TEST(MacCounterTest, CountsABackwardAsOneForwardPerGradient) {
  const torch::Tensor w = torch::randn({4, 3, 3, 3}).set_requires_grad(true);
  const int64_t forward = 2 * 4 * 8 * 10 * 27;
  for (bool input_grad : {false, true}) {
    const torch::Tensor x = torch::randn({2, 3, 8, 10}).set_requires_grad(input_grad);
    const MacCounter counter;
    torch::conv2d(x, w, {}, 1, 1).sum().backward();
    EXPECT_EQ(counter.macs(), forward * (input_grad ? 3 : 2)) << "input grad " << input_grad;
  }
}

TEST(MacCounterTest, CountsMatrixProductsOnceHoweverTheyAreReached) {
  const torch::Tensor w = torch::randn({3, 7});
  const MacCounter counter;
  torch::nn::functional::linear(torch::randn({5, 7}), w);  // addmm
  EXPECT_EQ(counter.macs(), 5 * 7 * 3);
  torch::nn::functional::linear(torch::randn({2, 5, 7}), w);  // matmul -> mm
  EXPECT_EQ(counter.macs(), 5 * 7 * 3 + 2 * 5 * 7 * 3);
  torch::bmm(torch::randn({4, 2, 3}), torch::randn({4, 3, 5}));
  EXPECT_EQ(counter.macs(), 5 * 7 * 3 + 2 * 5 * 7 * 3 + 4 * 2 * 3 * 5);
  torch::relu(torch::randn({100})) * 2.0;  // elementwise: not counted
  EXPECT_EQ(counter.macs(), 5 * 7 * 3 + 2 * 5 * 7 * 3 + 4 * 2 * 3 * 5);
}

TEST(MacCounterTest, OneCounterAtATime) {
  const MacCounter counter;
  EXPECT_THROW(MacCounter(), std::logic_error);
}

}  // namespace
}  // namespace msact::policy
