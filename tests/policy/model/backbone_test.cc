#include "services/policy/model/backbone.h"

#include <gtest/gtest.h>

namespace msact::policy {
namespace {

TEST(BackboneTest, BackboneFreezesStemAndLayer1LikeAct) {
  ResNet18Backbone dut(8);
  for (const auto& item : dut->named_parameters()) {
    const bool frozen = item.key().rfind("conv1", 0) == 0 || item.key().rfind("layer1", 0) == 0;
    EXPECT_EQ(item.value().requires_grad(), !frozen) << item.key();
  }
}

// Stride 32 with torchvision's names, so that an ImageNet state dict maps onto it; the frozen
// batch norms keep their statistics in training mode.
TEST(BackboneTest, FeaturesAreAtStride32AndFrozenBatchNormHoldsInTraining) {
  torch::manual_seed(2);
  ResNet18Backbone dut(8);
  dut->train();
  const torch::Tensor images = torch::randn({2, 3, 64, 96});
  const torch::Tensor features = dut->forward(images);
  EXPECT_EQ(features.sizes(), torch::IntArrayRef({2, dut->num_channels(), 2, 3}));
  EXPECT_EQ(dut->num_channels(), 64);
  bool named = false;
  for (const auto& item : dut->named_buffers()) {
    named |= item.key() == "layer2.0.downsample.1.running_var";
  }
  EXPECT_TRUE(named);
  EXPECT_TRUE(torch::equal(dut->forward(images), features)) << "no batch statistics in training";
}

}  // namespace
}  // namespace msact::policy
