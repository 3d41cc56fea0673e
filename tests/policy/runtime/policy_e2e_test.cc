// The whole loop over real LCM, each part its own process: scripted episodes from msact-sim, a
// tiny MSACT trained on them by msact-policy train, then msact-policy serve answering msact-sim
// eval, once in lockstep and once in realtime. Ticks must be answered, and POLICY_ATTENTION must
// carry points inside the image.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "msact/attention_points_t.hpp"
#include "services/common/lcm_node.h"
#include "tests/common/test_support.h"
#include "tests/common/tiny_checkpoint.h"

namespace msact {
namespace {

namespace fs = std::filesystem;

using testing::SpawnProcess;
using testing::WaitProcess;

class PolicyEndToEndTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    temp_ = std::make_unique<testing::ScopedTempDir>("msact_policy_e2e");
  }
  static void TearDownTestSuite() { temp_.reset(); }

  // One dataset and one checkpoint per variant serve every case this process runs (ctest runs
  // each case in a process of its own).
  static fs::path Checkpoint(const std::string& variant) {
    return testing::TinyCheckpoint(temp_->path(), variant, MSACT_SIM_BINARY, MSACT_POLICY_BINARY);
  }

  // Serves the checkpoint against `msact-sim eval --mode mode` for one episode of `ticks`;
  // returns the eval report and collects POLICY_ATTENTION into attention_.
  nlohmann::json Evaluate(const fs::path& checkpoint, const std::string& mode, int ticks) {
    EXPECT_TRUE(fs::exists(checkpoint / "config.json")) << "training failed";
    // The cases run one after the other, so they may share this process's port.
    const std::string url = testing::UniqueUdpmUrl(35000);
    LcmNode node(url, "policy-e2e-test");
    node.Subscribe<attention_points_t>(
        "POLICY_ATTENTION",
        [&](const attention_points_t& m, const ReceiveInfo&) { attention_.push_back(m); }, 1000);
    const pid_t policy =
        SpawnProcess({MSACT_POLICY_BINARY, "serve", "--checkpoint", checkpoint.string(),
                      "--lcm-url", url, "--threads", "1", "--log-level", "warn"});
    EXPECT_GT(policy, 0);
    const fs::path report_path =
        temp_->path() /
        ("eval_" + checkpoint.parent_path().filename().string() + "_" + mode + ".json");
    const pid_t eval = SpawnProcess({MSACT_SIM_BINARY,
                                     "eval",
                                     "--mode",
                                     mode,
                                     "--lcm-url",
                                     url,
                                     "--task",
                                     "transfer_cube",
                                     "--episodes",
                                     "1",
                                     "--episode-ticks",
                                     std::to_string(ticks),
                                     "--cameras",
                                     "top",
                                     "--image",
                                     "48x64",
                                     "--json",
                                     report_path.string(),
                                     "--wait-for-policy",
                                     "60s",
                                     "--log-level",
                                     "warn"});
    EXPECT_GT(eval, 0);
    int eval_status = -1;
    for (;;) {
      node.HandleFor(10);
      eval_status = testing::PollProcess(eval);
      if (eval_status != -2) break;
    }
    node.HandleFor(100);
    kill(policy, SIGTERM);
    EXPECT_EQ(eval_status, 0);
    EXPECT_EQ(WaitProcess(policy), 0);
    std::ifstream report_file(report_path);
    EXPECT_TRUE(report_file.good());
    return report_file.good() ? nlohmann::json::parse(report_file) : nlohmann::json{};
  }

  void ExpectAttentionInsideTheImage(size_t at_least) const {
    ASSERT_GE(attention_.size(), at_least);
    for (const auto& a : attention_) {
      ASSERT_EQ(a.num_cameras, 1);
      EXPECT_EQ(a.image_width[0], 64);
      for (int n = 0; n < a.num_points; ++n) {
        EXPECT_GE(a.points_xy[0][n][0], 0.f);
        EXPECT_LE(a.points_xy[0][n][0], 1.f);
        EXPECT_GE(a.points_px[0][n][1], 0.f);
        EXPECT_LE(a.points_px[0][n][1], 47.f);
      }
    }
  }

  static std::unique_ptr<testing::ScopedTempDir> temp_;
  std::vector<attention_points_t> attention_;
};

std::unique_ptr<testing::ScopedTempDir> PolicyEndToEndTest::temp_;

TEST_F(PolicyEndToEndTest, TrainedCheckpointDrivesTheSimInLockstep) {
  const nlohmann::json report = Evaluate(Checkpoint("msact"), "lockstep", 40);
  ASSERT_TRUE(report.contains("per_episode"));
  EXPECT_EQ(report["per_episode"][0]["ticks"], 40);
  EXPECT_EQ(report["per_episode"][0]["answered_ticks"], 40) << "a tick went unanswered";
  ExpectAttentionInsideTheImage(40);
}

// On the 50 Hz wall clock the policy answers every state from its ensembled chunks, however
// long an inference takes; a tick goes unanswered only when the command misses the 20 ms tick,
// which a 2-core machine running other tests beside this one does now and then.
TEST_F(PolicyEndToEndTest, TrainedCheckpointDrivesTheSimInRealtime) {
  const int ticks = 100;
  const nlohmann::json report = Evaluate(Checkpoint("msact"), "realtime", ticks);
  ASSERT_TRUE(report.contains("per_episode"));
  EXPECT_EQ(report["per_episode"][0]["ticks"], ticks);
  EXPECT_GE(report["per_episode"][0]["answered_ticks"].get<int>(), ticks * 2 / 3);
  ExpectAttentionInsideTheImage(1);
}

// Every variant `msact-policy train` builds trains on the sim's scripted episodes, and its
// checkpoint serves the sim over LCM.
class PolicyVariantEndToEndTest : public PolicyEndToEndTest,
                                  public ::testing::WithParamInterface<const char*> {};

TEST_P(PolicyVariantEndToEndTest, TrainedCheckpointServesTheSim) {
  const nlohmann::json report = Evaluate(Checkpoint(GetParam()), "lockstep", 20);
  ASSERT_TRUE(report.contains("per_episode"));
  EXPECT_EQ(report["per_episode"][0]["answered_ticks"], 20) << "a tick went unanswered";
  if (std::string(GetParam()) != "act") ExpectAttentionInsideTheImage(20);
}

INSTANTIATE_TEST_SUITE_P(Variants, PolicyVariantEndToEndTest, ::testing::Values("act", "sa"),
                         [](const auto& info) { return std::string(info.param); });

}  // namespace
}  // namespace msact
