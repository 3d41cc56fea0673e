#include "services/policy/model/spatial_attention.h"

#include <gtest/gtest.h>

#include "services/policy/model/precision.h"
#include "tests/policy/model/tiny_model.h"

namespace msact::policy {
namespace {

// A tiny attention module of one variant, in eval mode, and two random frames at its input size.
struct TinyAttention {
  explicit TinyAttention(Variant variant) : config(TinyConfig(variant, 1)), module(config) {
    module->eval();
    frames = torch::rand({2, 3, config.attention_image_height_px, config.attention_image_width_px});
  }
  ModelConfig config;
  SpatialAttention module;
  torch::Tensor frames;
};

TEST(SpatialAttentionTest, SoftArgmaxIsExactOnOneHotMaps) {
  torch::Tensor maps = torch::zeros({2, 3, 5, 7});
  maps.index_put_({0, 0, 3, 5}, 1.0);
  maps.index_put_({0, 1, 0, 0}, 1.0);
  maps.index_put_({0, 2, 4, 6}, 1.0);
  maps.index_put_({1, 0, 2, 1}, 1.0);
  maps.index_put_({1, 1, 4, 0}, 1.0);
  maps.index_put_({1, 2, 1, 3}, 1.0);
  const torch::Tensor dut = SoftArgmax2d(maps, 0.001);
  const torch::Tensor expected = torch::tensor({5 / 6.0, 3 / 4.0, 0.0, 0.0, 1.0, 1.0,  //
                                                1 / 6.0, 2 / 4.0, 0.0, 1.0, 3 / 6.0, 1 / 4.0})
                                     .view({2, 3, 2})
                                     .to(torch::kFloat32);
  EXPECT_TRUE(torch::equal(dut, expected)) << dut;
  // Huge logits stay finite: the softmax is max-subtracted.
  EXPECT_TRUE(torch::isfinite(SoftArgmax2d(maps * 1e4, 0.001)).all().item<bool>());
}

TEST(SpatialAttentionTest, SoftArgmaxIsDifferentiable) {
  const torch::Tensor maps = torch::randn({1, 2, 4, 5}, torch::kFloat64).set_requires_grad(true);
  const torch::Tensor weights = torch::randn({1, 2, 2}, torch::kFloat64);
  (SoftArgmax2d(maps, 0.5) * weights).sum().backward();
  const torch::Tensor grad = maps.grad();
  ASSERT_TRUE(grad.defined());
  // Compare with central differences at every pixel.
  constexpr double kStep = 1e-6;
  torch::NoGradGuard no_grad;
  for (int64_t i = 0; i < maps.numel(); ++i) {
    torch::Tensor plus = maps.detach().clone(), minus = maps.detach().clone();
    plus.view(-1)[i] += kStep;
    minus.view(-1)[i] -= kStep;
    const double numeric =
        ((SoftArgmax2d(plus, 0.5) * weights).sum() - (SoftArgmax2d(minus, 0.5) * weights).sum())
            .item<double>() /
        (2 * kStep);
    EXPECT_NEAR(grad.view(-1)[i].item<double>(), numeric, 1e-6) << "pixel " << i;
  }
}

// Under bfloat16 autocast only the convolutions run in bfloat16: the map, its soft-argmax and the
// points are float32, and the expectation is the float32 one (a bfloat16 product would round
// the points to 3 significant digits).
TEST(SpatialAttentionTest, PointsStayFloat32UnderBfloat16Autocast) {
  torch::manual_seed(7);
  const torch::Tensor logits = torch::randn({2, 3, 9, 13}) * 3.0;
  const torch::Tensor fp32 = ExpectedPixelCoordinates(logits);
  const AutocastScope autocast(Precision::kBfloat16, torch::kCPU);
  const torch::Tensor under_autocast = ExpectedPixelCoordinates(logits);
  EXPECT_EQ(under_autocast.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::allclose(under_autocast, fp32, 1e-6, 1e-7))
      << (under_autocast.to(torch::kFloat32) - fp32).abs().max();
  for (Variant variant : {Variant::kSa, Variant::kMsact}) {
    TinyAttention dut(variant);
    EXPECT_EQ(dut.module->FusedMap(dut.frames).scalar_type(), torch::kFloat32) << ToString(variant);
    EXPECT_EQ(dut.module->forward(dut.frames).scalar_type(), torch::kFloat32) << ToString(variant);
  }
}

// kMsact multiplies the stage Queries with a full-resolution Key; kSa has no Key and reads its
// points off the last stage: the two are different modules, and SA's map is coarser.
TEST(SpatialAttentionTest, MsaFusesAtTheInputResolutionAndSaAtTheLastStages) {
  torch::manual_seed(5);
  for (Variant variant : {Variant::kSa, Variant::kMsact}) {
    TinyAttention dut(variant);
    const ModelConfig& c = dut.config;
    const torch::Tensor map = dut.module->FusedMap(dut.frames);
    const torch::Tensor points = dut.module->forward(dut.frames);
    EXPECT_EQ(map.size(1), c.num_points);
    if (variant == Variant::kMsact) {
      EXPECT_EQ(map.size(2), c.attention_image_height_px);
      EXPECT_EQ(map.size(3), c.attention_image_width_px);
    } else {
      EXPECT_LT(map.size(2), c.attention_image_height_px);
    }
    ASSERT_EQ(points.sizes(), torch::IntArrayRef({2, c.num_points, 2}));
    EXPECT_TRUE(((points >= 0) & (points <= 1)).all().item<bool>());
    bool has_key = false;
    for (const auto& item : dut.module->named_parameters())
      has_key |= item.key() == "key_proj.weight";
    EXPECT_EQ(has_key, variant == Variant::kMsact);
  }
  EXPECT_THROW(SpatialAttention(TinyConfig(Variant::kAct, 1)), PolicyConfigError);
}

}  // namespace
}  // namespace msact::policy
