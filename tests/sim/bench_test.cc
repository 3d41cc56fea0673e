#include "services/sim/bench.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "services/sim/aloha_sim.h"
#include "services/sim/scene_xml.h"
#include "tests/common/test_support.h"

namespace msact::sim {
namespace {

// `msact-sim bench` at toy sizes: what it prints, not how fast anything is.
class SimBenchTest : public ::testing::Test {
 protected:
  SimBenchTest() {
    config_.cameras = {"top"};
    config_.image_width_px = 32;
    config_.image_height_px = 24;
    config_.scripted_seeds = 0;
  }
  std::string Run(int* code) {
    ::testing::internal::CaptureStdout();
    try {
      *code = RunBenchmarks(config_);
    } catch (...) {
      ::testing::internal::GetCapturedStdout();
      throw;
    }
    std::fflush(stdout);
    return ::testing::internal::GetCapturedStdout();
  }
  static bool Has(const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
  }

  BenchConfig config_;
};

TEST_F(SimBenchTest, PrintsPhysicsRenderingAndTickFiguresOfTheBuiltInScene) {
  int code = -1;
  const std::string out = Run(&code);
  EXPECT_EQ(code, 0);
  EXPECT_EQ(out.rfind("msact-sim bench\nscene built-in\n  physics: ", 0), 0u) << out;
  EXPECT_TRUE(Has(out, "  render top         24x32: ")) << out;
  EXPECT_TRUE(Has(out, "  msact-sim --mode fast, 1 camera(s) 24x32 raw: ")) << out;
  EXPECT_TRUE(Has(out, "; realtime needs 50\n")) << out;
  EXPECT_FALSE(Has(out, "scripted")) << "no seeds asked for";
}

// A camera the scene lacks is reported, and the other figures are still measured.
TEST_F(SimBenchTest, ACameraTheSceneLacksIsReportedAndLeftOut) {
  config_.cameras = {"top", "ceiling"};
  int code = -1;
  const std::string out = Run(&code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_TRUE(Has(out, "  render ceiling    : the scene has no such camera\n")) << out;
  EXPECT_TRUE(Has(out, "  msact-sim --mode fast, 1 camera(s) 24x32 raw: ")) << out;
}

TEST_F(SimBenchTest, EachExtraSceneIsMeasuredAfterTheBuiltInOneAndAMissingOneIsAnError) {
  const testing::ScopedTempDir temp("msact_sim_bench");
  const std::string scene = temp / "scene.xml";
  std::ofstream(scene) << AlohaSceneXml(TaskId::kTransferCube, ArmDrive::kJointPosition);
  config_.scene_files = {scene};
  int code = -1;
  const std::string out = Run(&code);
  EXPECT_EQ(code, 0);
  const size_t built_in = out.find("scene built-in\n");
  const size_t extra = out.find("scene " + scene + "\n");
  ASSERT_NE(built_in, std::string::npos) << out;
  ASSERT_NE(extra, std::string::npos) << out;
  EXPECT_LT(built_in, extra);
  EXPECT_TRUE(Has(out.substr(extra), "  render top ")) << out;
  config_.scene_files = {temp / "missing.xml"};
  EXPECT_THROW(Run(&code), SceneError);
}

TEST_F(SimBenchTest, ScriptedSuccessIsCountedPerTask) {
  config_.cameras = {};
  config_.scripted_seeds = 1;
  int code = -1;
  const std::string out = Run(&code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Has(out, "scripted transfer_cube: 1/1 succeeded (100.0%), ")) << out;
  EXPECT_TRUE(Has(out, "scripted insertion    : ")) << out;
  EXPECT_TRUE(Has(out, "/1 succeeded (")) << out;
  EXPECT_LT(out.find("scripted transfer_cube"), out.find("scripted insertion")) << out;
}

}  // namespace
}  // namespace msact::sim
