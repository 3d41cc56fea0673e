#include "services/policy/model/image_ops.h"

#include <gtest/gtest.h>

namespace msact::policy {
namespace {

TEST(ImageOpsTest, ShrinkingAveragesAreasAndKeepsUint8) {
  // One 2x4 image whose 2x2 blocks average to 10 and 101.
  const torch::Tensor image =
      torch::tensor({0, 20, 100, 102, 10, 10, 100, 102}, torch::kUInt8).view({1, 1, 2, 4});
  const torch::Tensor rgb = image.expand({1, 3, 2, 4}).contiguous();
  const torch::Tensor dut = ResizeImages(rgb, 1, 2);
  ASSERT_EQ(dut.scalar_type(), torch::kUInt8);
  ASSERT_EQ(dut.sizes(), torch::IntArrayRef({1, 3, 1, 2}));
  EXPECT_EQ(dut[0][1][0][0].item<int>(), 10);
  EXPECT_EQ(dut[0][1][0][1].item<int>(), 101);
  EXPECT_TRUE(ResizeImages(rgb, 2, 4).is_same(rgb)) << "the same size is not copied";
}

TEST(ImageOpsTest, LeadingDimensionsAreKeptAndEnlargingIsBilinear) {
  const torch::Tensor frames = torch::rand({2, 5, 3, 4, 6});  // (B, K, 3, H, W), as L_att's
  const torch::Tensor dut = ResizeImages(frames, 8, 12);
  EXPECT_EQ(dut.sizes(), torch::IntArrayRef({2, 5, 3, 8, 12}));
  EXPECT_NEAR(dut.mean().item<double>(), frames.mean().item<double>(), 0.05);
  EXPECT_THROW(ResizeImages(torch::rand({2, 4, 6}), 8, 12), c10::Error) << "not 3 channels";
}

TEST(ImageOpsTest, UnitFloatScalesBytesOnly) {
  const torch::Tensor bytes = torch::tensor({0, 51, 255}, torch::kUInt8);
  EXPECT_TRUE(torch::allclose(ToUnitFloat(bytes), torch::tensor({0.0f, 0.2f, 1.0f})));
  const torch::Tensor floats = torch::tensor({0.5f, 2.0f});
  EXPECT_TRUE(torch::equal(ToUnitFloat(floats), floats));
}

}  // namespace
}  // namespace msact::policy
