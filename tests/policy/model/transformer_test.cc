#include "services/policy/model/transformer.h"

#include <gtest/gtest.h>

#include "tests/policy/model/tiny_model.h"

namespace msact::policy {
namespace {

// The CVAE encoder masks the padded steps of a chunk: what they hold must not reach the others.
TEST(TransformerTest, AMaskedKeyDoesNotReachTheOtherTokens) {
  torch::manual_seed(6);
  const ModelConfig c = TinyConfig(Variant::kAct, 1);
  EncoderLayer dut(c);
  dut->eval();
  torch::NoGradGuard no_grad;
  const int64_t length = 5, batch = 2;
  torch::Tensor src = torch::randn({length, batch, c.hidden_dim});
  const torch::Tensor pos = torch::randn({length, 1, c.hidden_dim});
  torch::Tensor mask = torch::zeros({batch, length}, torch::kBool);
  mask.index_put_({torch::indexing::Slice(), length - 1}, true);
  const torch::Tensor before = dut->forward(src, pos, mask);
  src[length - 1] = torch::randn({batch, c.hidden_dim}) * 10;
  const torch::Tensor after = dut->forward(src, pos, mask);
  EXPECT_TRUE(
      torch::allclose(before.slice(0, 0, length - 1), after.slice(0, 0, length - 1), 1e-5, 1e-6));
  const torch::Tensor unmasked = dut->forward(src, pos, {});
  EXPECT_FALSE(torch::allclose(unmasked.slice(0, 0, length - 1), after.slice(0, 0, length - 1)));
}

TEST(TransformerTest, TheDecoderReturnsItsCrossAttentionAsADistributionOverTheMemory) {
  torch::manual_seed(7);
  const ModelConfig c = TinyConfig(Variant::kAct, 1);
  DecoderLayer dut(c);
  dut->eval();
  torch::NoGradGuard no_grad;
  const int64_t queries = 4, memory_length = 9, batch = 2;
  torch::Tensor weights;
  const torch::Tensor out = dut->forward(torch::zeros({queries, batch, c.hidden_dim}),
                                         torch::randn({memory_length, batch, c.hidden_dim}),
                                         torch::randn({memory_length, 1, c.hidden_dim}),
                                         torch::randn({queries, 1, c.hidden_dim}), &weights);
  EXPECT_EQ(out.sizes(), torch::IntArrayRef({queries, batch, c.hidden_dim}));
  ASSERT_EQ(weights.sizes(), torch::IntArrayRef({batch, queries, memory_length}));
  EXPECT_TRUE(torch::allclose(weights.sum(-1), torch::ones({batch, queries})));
}

}  // namespace
}  // namespace msact::policy
