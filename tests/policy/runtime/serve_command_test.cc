#include "services/policy/runtime/serve_command.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "services/common/shutdown.h"
#include "services/policy/model/checkpoint.h"
#include "tests/common/test_support.h"
#include "tests/policy/model/tiny_model.h"

namespace msact::policy {
namespace {

// Parses `args` as the command line `msact-policy serve <args>`.
ServeFlags ParseServe(const std::string& args) {
  CLI::App app("msact-policy");
  ServeFlags flags;
  AddServeCommand(app, &flags);
  app.parse("serve " + args, false);
  return flags;
}

TEST(ServeCommandTest, FlagsFillTheServeSettingsWithDurationsInTheirUnits) {
  const ServeFlags flags = ParseServe(
      "--checkpoint /runs/cube/final --max-frame-age 40ms --precision bf16 --answer wait");
  EXPECT_EQ(flags.checkpoint, "/runs/cube/final");
  EXPECT_EQ(flags.max_frame_age_us, 40'000);
  EXPECT_EQ(flags.precision, "bf16");
  EXPECT_EQ(flags.answer, "wait");
  EXPECT_EQ(flags.threads, 2);  // the default
  EXPECT_THROW(ParseServe("--checkpoint x --max-frame-age 40"), CLI::ParseError);
  EXPECT_THROW(ParseServe("--max-frame-age 40ms"), CLI::ParseError);  // no checkpoint
}

TEST(ServeCommandTest, AMissingCheckpointStopsTheServiceBeforeItListens) {
  ServeFlags flags;
  flags.common.lcm_url = "memq://";
  flags.checkpoint = "/nonexistent/msact/checkpoint";
  try {
    RunServeCommand(flags);
    FAIL() << "served nothing";
  } catch (const std::exception& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent/msact/checkpoint"), std::string::npos)
        << error.what();
  }
}

TEST(ServeCommandTest, ServesACheckpointUntilSigtermAndExitsCleanly) {
  msact::testing::ScopedTempDir dir("msact_serve_command");
  ModelConfig config = TinyConfig(Variant::kAct, 1);
  config.num_joints = 14;
  MsactModel model(config);
  NormStats stats;
  stats.qpos_mean.assign(14, 0.f);
  stats.qpos_std.assign(14, 1.f);
  stats.action_mean.assign(14, 0.f);
  stats.action_std.assign(14, 1.f);
  SaveCheckpoint(dir / "checkpoint", model, stats);
  ServeFlags flags;
  flags.common.lcm_url = "memq://";
  flags.common.log_level = "warn";
  flags.checkpoint = dir / "checkpoint";
  flags.threads = 1;
  // The handler is in place before the signal can come (RunServeCommand installs it again).
  InstallShutdownHandlers();
  std::thread stopper([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    kill(getpid(), SIGTERM);
  });
  const int code = RunServeCommand(flags);
  stopper.join();
  ClearShutdownRequest();
  EXPECT_EQ(code, 0);
}

TEST(ServeCommandTest, VizWithoutAttentionMessagesGivesUpAtItsTimeoutAndFails) {
  msact::testing::ScopedTempDir dir("msact_viz_command");
  CLI::App app("msact-policy");
  VizFlags flags;
  AddVizCommand(app, &flags);
  app.parse("viz --out " + (dir / "out") + " --lcm-url memq:// --timeout 0.3s", false);
  EXPECT_DOUBLE_EQ(flags.timeout_s, 0.3);
  flags.common.log_level = "warn";
  EXPECT_EQ(RunVizCommand(flags), 1);
  EXPECT_TRUE(std::filesystem::is_directory(dir / "out"));
}

}  // namespace
}  // namespace msact::policy
