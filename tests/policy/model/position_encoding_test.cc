#include "services/policy/model/position_encoding.h"

#include <gtest/gtest.h>

#include <cmath>

namespace msact::policy {
namespace {

TEST(PositionEncodingTest, SinusoidTableIsActsSinAndCosPairs) {
  const torch::Tensor dut = SinusoidTable(5, 6);
  ASSERT_EQ(dut.sizes(), torch::IntArrayRef({5, 6}));
  for (int p = 0; p < 5; ++p) {
    for (int i = 0; i < 3; ++i) {
      const double angle = p / std::pow(10000.0, 2.0 * i / 6);
      EXPECT_NEAR(dut[p][2 * i].item<double>(), std::sin(angle), 1e-6);
      EXPECT_NEAR(dut[p][2 * i + 1].item<double>(), std::cos(angle), 1e-6);
    }
  }
}

// The first half of the channels encodes the row, the second the column, each normalised to
// the map's extent: a 3x4 map's last row and last column reach 2*pi.
TEST(PositionEncodingTest, SineEmbedding2dEncodesRowsThenColumns) {
  const torch::Tensor dut = SinePositionEmbedding2d(3, 4, 8, torch::kCPU);
  ASSERT_EQ(dut.sizes(), torch::IntArrayRef({1, 8, 3, 4}));
  const torch::Tensor y_half = dut.slice(1, 0, 4), x_half = dut.slice(1, 4, 8);
  EXPECT_TRUE(torch::allclose(y_half, y_half.select(3, 0).unsqueeze(3).expand_as(y_half)));
  EXPECT_TRUE(torch::allclose(x_half, x_half.select(2, 0).unsqueeze(2).expand_as(x_half)));
  constexpr double kTwoPi = 2 * 3.14159265358979323846;
  EXPECT_NEAR(dut[0][0][2][0].item<double>(), std::sin(3 / (3 + 1e-6) * kTwoPi), 1e-5);
  EXPECT_NEAR(dut[0][4][0][3].item<double>(), std::sin(4 / (4 + 1e-6) * kTwoPi), 1e-5);
  EXPECT_FALSE(torch::allclose(dut[0][0][0][0], dut[0][0][1][0]));
}

}  // namespace
}  // namespace msact::policy
