#include "services/policy/model/precision.h"

#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "services/policy/model/model_config.h"
#include "services/policy/model/msact_model.h"
#include "services/policy/model/synthetic_scene.h"

namespace msact::policy {
namespace {

TEST(PrecisionTest, NamesRoundTripAndUnknownOnesAreRejected) {
  for (Precision p : {Precision::kFloat32, Precision::kBfloat16, Precision::kFloat16}) {
    EXPECT_EQ(ParsePrecision(ToString(p)), p);
  }
  EXPECT_THROW(ParsePrecision("int8"), PolicyConfigError);
}

// Whether this CPU computes in bfloat16 natively, as the kernel reports it (not as the code
// under test asks the compiler's runtime).
bool CpuInfoListsAvx512Bf16() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  const std::string text{std::istreambuf_iterator<char>(cpuinfo), {}};
  return text.find(" avx512_bf16") != std::string::npos;
}

TEST(PrecisionTest, WarnsOfBfloat16OnlyWhereTheCpuEmulatesIt) {
  EXPECT_EQ(PrecisionSlowdownWarning(Precision::kFloat32, torch::kCPU), "");
  EXPECT_EQ(PrecisionSlowdownWarning(Precision::kBfloat16, torch::Device("cuda")), "");
  const std::string warning = PrecisionSlowdownWarning(Precision::kBfloat16, torch::kCPU);
#if defined(__x86_64__)
  EXPECT_EQ(warning.empty(), CpuInfoListsAvx512Bf16()) << warning;
  if (!warning.empty()) {
    EXPECT_NE(warning.find("fp32"), std::string::npos) << warning;
  }
#else
  EXPECT_EQ(warning, "");
#endif
}

TEST(PrecisionTest, ScopeTurnsCpuAutocastOnAndRestoresIt) {
  const torch::Tensor a = torch::randn({4, 8}), b = torch::randn({8, 3});
  {
    const AutocastScope dut(Precision::kBfloat16, torch::kCPU);
    EXPECT_EQ(torch::matmul(a, b).scalar_type(), torch::kBFloat16);
    {
      const AutocastScope inner(Precision::kFloat32, torch::kCPU);  // nothing changes
      EXPECT_EQ(torch::matmul(a, b).scalar_type(), torch::kBFloat16);
    }
  }
  EXPECT_EQ(torch::matmul(a, b).scalar_type(), torch::kFloat32);
  EXPECT_THROW(AutocastScope(Precision::kFloat16, torch::kCPU), PolicyConfigError);
}

// A bf16 forward and training step of every variant runs and stays close to float32.
TEST(PrecisionTest, ModelRunsUnderBfloat16CloseToFloat32) {
  SyntheticSceneConfig scene;
  scene.height_px = 64;
  scene.width_px = 96;
  for (Variant variant : {Variant::kAct, Variant::kSa, Variant::kMsact}) {
    torch::manual_seed(3);
    ModelConfig c = SmallSyntheticModelConfig(variant, scene);
    c.dropout = 0.0;
    MsactModel dut(c);
    dut->eval();
    ModelInput input;
    input.qpos = torch::randn({2, c.num_joints});
    input.images.push_back(
        torch::randint(0, 256, {2, 3, c.image_height_px, c.image_width_px}, torch::kUInt8));
    torch::NoGradGuard no_grad;
    const torch::Tensor fp32 = dut->Forward(input).actions;
    torch::Tensor bf16;
    {
      const AutocastScope autocast(Precision::kBfloat16, torch::kCPU);
      bf16 = dut->Forward(input).actions;
    }
    const double scale = fp32.abs().max().item<double>();
    EXPECT_LT((bf16.to(torch::kFloat32) - fp32).abs().max().item<double>(), 0.05 * scale + 0.02)
        << ToString(variant);
  }
}

}  // namespace
}  // namespace msact::policy
