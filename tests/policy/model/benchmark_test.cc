#include "services/policy/model/benchmark.h"

#include <gtest/gtest.h>

#include <cstring>
#include <sstream>

namespace msact::policy {
namespace {

// The load doubles half-way through; each pair sees it alike, so the ratio stays 1.1, where a
// ratio of the two medians would not.
TEST(PairedRatioTest, IsTheMedianOfBackToBackRatiosWhateverTheLoadDoes) {
  const std::vector<double> act = {100, 100, 100, 200, 200, 200, 200};
  const std::vector<double> variant = {110, 110, 110, 220, 220, 220, 999};
  EXPECT_NEAR(PairedRatio(act, variant), 1.1, 1e-12);
}

TEST(PairedRatioTest, IgnoresUnpairedPassesAndIsZeroWithoutPairs) {
  EXPECT_NEAR(PairedRatio({10, 20}, {30, 40, 50}), 2.0, 1e-12);  // ratios 3 and 2: median 2
  EXPECT_EQ(PairedRatio({}, {1}), 0.0);
}

TEST(LoadedLibrariesTest, NamesTheMappedFilesThatMatch) {
  EXPECT_NE(LoadedLibraries({"libc.so", "libc-"}).find("/libc"), std::string::npos);
  EXPECT_EQ(LoadedLibraries({"no-such-library"}), "none");
#ifdef MSACT_LINKS_TCMALLOC
  // The build links tcmalloc into every LibTorch program; the linker must not have dropped it.
  EXPECT_NE(LoadedLibraries({"tcmalloc"}), "none");
#endif
}

// A toy run (tiny model, 48x64, batch 2): every part of the report is there, and the targets
// are judged on the figures the run measured.
TEST(PolicyBenchTest, ReportsTheAttentionModulesByOpAndJudgesTheTargets) {
  BenchOptions options;
  options.image_height_px = 48;
  options.image_width_px = 64;
  options.warmup_iterations = 0;
  options.iterations = 2;
  options.train_batch_size = 2;
  options.train_iterations = 2;
  options.threads = 1;
  options.model_config_json = MSACT_SOURCE_DIR "/config/models/tiny.json";
  std::ostringstream out;
  ASSERT_EQ(RunBench(options, out), 0);
  const std::string report = out.str();
  const auto has = [&](const std::string& part) { return report.find(part) != std::string::npos; };
  EXPECT_TRUE(has("\nallocator: ")) << report;
  EXPECT_TRUE(has("attention modules fwd+bwd")) << report;
  EXPECT_TRUE(has("attention modules by op (self time of one profiled pass): ")) << report;
  EXPECT_TRUE(has(" convolution ")) << report;
  EXPECT_TRUE(has(" batch norm ")) << report;
  // The shares of the op classes add up to the whole pass.
  const size_t by_op = report.find("by op (self time of one profiled pass):");
  std::istringstream shares(report.substr(by_op, report.find('\n', by_op) - by_op));
  double sum = 0;
  for (std::string word; shares >> word;) {
    if (word.size() > 1 && word.back() == '%') sum += std::stod(word);
  }
  EXPECT_NEAR(sum, 100, 4) << report;
  // And the ops behind them, by LibTorch's name (the fused map kernel by its own).
  const size_t largest = report.find("\n       largest ops: ");
  ASSERT_NE(largest, std::string::npos) << report;
  const std::string largest_line =
      report.substr(largest + 1, report.find('\n', largest + 1) - largest);
  EXPECT_NE(largest_line.find("aten::"), std::string::npos) << report;
  EXPECT_NE(largest_line.find("FusedAttentionPoints"), std::string::npos) << report;
  // The arithmetic of each step: MSACT's is ACT's and the attention modules'.
  constexpr const char* kArithmetic = "step arithmetic (convolutions and matrix products): ";
  const size_t act_arithmetic = report.find(kArithmetic);
  const size_t msact_arithmetic = report.find(kArithmetic, act_arithmetic + 1);
  ASSERT_NE(msact_arithmetic, std::string::npos) << report;
  const double act_gflop = std::stod(report.substr(act_arithmetic + std::strlen(kArithmetic)));
  const double msact_gflop = std::stod(report.substr(msact_arithmetic + std::strlen(kArithmetic)));
  const size_t attention = report.find("; attention modules ", msact_arithmetic);
  ASSERT_NE(attention, std::string::npos) << report;
  const double attention_gflop =
      std::stod(report.substr(attention + std::strlen("; attention modules ")));
  EXPECT_GT(act_gflop, 0) << report;
  EXPECT_GT(attention_gflop, 0) << report;
  EXPECT_GT(msact_gflop, act_gflop + 0.5 * attention_gflop) << report;
  EXPECT_TRUE(has("targets:\n  msact/act train step <= 1.25: ")) << report;
  // A toy model fits the memory target by far.
  EXPECT_TRUE(has("  act step tensor memory <= 4096 MiB: ")) << report;
  const size_t memory = report.find("  msact step tensor memory <= 4096 MiB: ");
  ASSERT_NE(memory, std::string::npos) << report;
  EXPECT_NE(report.find(" met\n", memory), std::string::npos) << report;

  // A step's memory is the subject's own: ACT's is the same with MSACT's model, gradients and
  // optimizer state alive beside it as without.
  constexpr const char* kStepMemory = "step: CPU tensor memory peak ";
  const auto act_step_mb = [&](const std::string& text) {
    const size_t at = text.find(kStepMemory);
    EXPECT_NE(at, std::string::npos) << text;
    return at == std::string::npos ? 0.0 : std::stod(text.substr(at + std::strlen(kStepMemory)));
  };
  options.variant = Variant::kAct;
  std::ostringstream alone;
  ASSERT_EQ(RunBench(options, alone), 0);
  const double alone_mb = act_step_mb(alone.str());
  EXPECT_GT(alone_mb, 0) << alone.str();
  EXPECT_NEAR(act_step_mb(report), alone_mb, 0.02 * alone_mb) << report << alone.str();
}

}  // namespace
}  // namespace msact::policy
