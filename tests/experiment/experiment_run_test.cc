// msact-experiment end to end on a toy protocol, with the real msact-sim record-scripted,
// msact-policy train / serve and msact-sim eval over udpm: killed with SIGKILL mid-training and
// mid-evaluation, then resumed, it must end with the results of an uninterrupted run.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include "tests/common/test_support.h"

namespace msact::experiment {
namespace {

namespace fs = std::filesystem;
using msact::testing::SpawnProcess;
using msact::testing::WaitProcess;

std::string ToyProtocol(const std::string& lcm_url, const std::string& lr = "1e-3") {
  return std::string(R"(
output_dir = "out"
tasks = ["transfer_cube"]
lcm_url = ")") +
         lcm_url + R"("
[demonstrations]
episodes = 2
episode_ticks = 40
image = "48x64"
[training]
model_config = ")" MSACT_TINY_MODEL R"("
steps = 60
batch = 2
lr = )" + lr +
         R"(
threads = 1
checkpoint_interval = 20
validation_interval = 20
[[variant]]
name = "act"
[[variant]]
name = "msact"
[evaluation]
episodes = 3
episode_ticks = 60
threads = 1
series_steps = [20]
series_episodes = 1
analysis_episodes = 1
)";
}

class ExperimentRunTest : public ::testing::Test {
 protected:
  /// Starts `msact-experiment run` on dir/protocol.toml, stdout and stderr to dir/run<N>.log.
  pid_t Start(const fs::path& dir) {
    const std::string log =
        (dir / ("run" + std::to_string(runs_[dir.string()]++) + ".log")).string();
    return SpawnProcess({"/bin/sh", "-c",
                         "exec " MSACT_EXPERIMENT_BINARY " run " +
                             (dir / "protocol.toml").string() + " >" + log + " 2>&1"});
  }
  int Run(const fs::path& dir) { return WaitProcess(Start(dir)); }

  /// Waits (up to 240 s) for `path`, then kills the runner with SIGKILL.
  void KillWhenExists(pid_t runner, const fs::path& path) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(240);
    while (!fs::exists(path) && std::chrono::steady_clock::now() < deadline) {
      ASSERT_EQ(msact::testing::PollProcess(runner), -2) << "finished before " << path;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(fs::exists(path));
    kill(runner, SIGKILL);
    WaitProcess(runner);
  }

  static std::string Read(const fs::path& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }

  /// What must not depend on interruptions: the training losses step by step (without the
  /// elapsed time) and every evaluated episode's outcome.
  static std::string Results(const fs::path& out) {
    std::string text;
    for (const char* variant : {"act", "msact"}) {
      std::ifstream csv(out / "train/transfer_cube" / variant / "metrics.csv");
      std::string line;
      while (std::getline(csv, line)) text += line.substr(0, line.rfind(',')) + "\n";
      for (const char* leaf : {"clean", "step_00000020"}) {
        const auto summary = nlohmann::json::parse(
            Read(out / "eval/transfer_cube" / variant / leaf / "summary.json"));
        text += summary["stages"].dump() + "\n";
        for (const auto& e : summary["per_episode"]) {
          text += e["seed"].dump() + " " + e["max_reward_stage"].dump() + " " + e["ticks"].dump() +
                  "\n";
        }
      }
    }
    return text;
  }

  msact::testing::ScopedTempDir root_{"msact_experiment"};
  std::map<std::string, int> runs_;  ///< per directory
};

TEST_F(ExperimentRunTest, KilledAndResumedRunEndsAsAnUninterruptedOneAndChangesAreRefused) {
  const std::string url = msact::testing::UniqueUdpmUrl(27100, 400);
  const fs::path straight = root_.path() / "straight", resumed = root_.path() / "resumed";
  for (const fs::path& dir : {straight, resumed}) {
    fs::create_directories(dir);
    std::ofstream(dir / "protocol.toml") << ToyProtocol(url);
  }
  ASSERT_EQ(Run(straight), 0) << Read(straight / "run0.log");
  const fs::path out = straight / "out";
  for (const char* made :
       {"report.md", "results.json", "learning_transfer_cube.png", "loss_transfer_cube.png",
        "demos/transfer_cube/episode_1.hdf5", "train/transfer_cube/msact/final/config.json",
        "eval/transfer_cube/msact/analysis/traces/episode_1000/trace.json",
        "eval/transfer_cube/msact/analysis/traces/episode_1000/frame_0.ppm",
        "attention_transfer_cube_msact.png", "intensity_transfer_cube_msact.png",
        "intensity_transfer_cube_act.png"}) {
    EXPECT_TRUE(fs::exists(out / made)) << made;
  }
  const std::string report = Read(out / "report.md");
  EXPECT_NE(report.find("| msact | "), std::string::npos) << report;
  EXPECT_NE(report.find("| train transfer_cube/msact | complete | 60/60"), std::string::npos);
  // Each stage names the commits of the programs that made it, not only the runner's.
  const auto record = nlohmann::json::parse(Read(out / "train/transfer_cube/msact/stage.json"));
  for (const char* program : {"msact-sim", "msact-policy"}) {
    const std::string build = record["child_builds"].value(program, "");
    EXPECT_FALSE(build.empty() || build == "unknown") << program << ": " << record.dump();
  }
  // Traced episodes give drift figures for msact (points) and intensities for both.
  const auto results = nlohmann::json::parse(Read(out / "results.json"));
  EXPECT_GT(results["tasks"]["transfer_cube"]["drift"]["msact"]["ticks"].get<int>(), 40);
  EXPECT_FALSE(results["tasks"]["transfer_cube"]["drift"].contains("act"));
  EXPECT_GT(results["tasks"]["transfer_cube"]["intensity"]["act"]["camera"].get<double>(), 0);
  EXPECT_GT(results["tasks"]["transfer_cube"]["intensity"]["msact"]["points"].get<double>(), 0);
  EXPECT_GT(results["tasks"]["transfer_cube"]["final_validation_loss"]["act"].get<double>(), 0);

  // Killed mid-training (after a checkpoint), then mid-evaluation (after an episode).
  KillWhenExists(Start(resumed), resumed /
                                     "out/train/transfer_cube/msact/checkpoints/step_00000020/"
                                     "training_state.json");
  KillWhenExists(Start(resumed),
                 resumed / "out/eval/transfer_cube/msact/clean/episodes/episode_1000.json");
  EXPECT_FALSE(fs::exists(resumed / "out/eval/transfer_cube/msact/clean/summary.json"));
  ASSERT_EQ(Run(resumed), 0) << Read(resumed / "run2.log");
  // The training outlived its runner by one step (PR_SET_PDEATHSIG's SIGTERM) and kept that
  // step as a checkpoint, from which the next run resumed.
  std::smatch resumed_from;
  const std::string run1 = Read(resumed / "run1.log");
  ASSERT_TRUE(
      std::regex_search(run1, resumed_from, std::regex(R"(msact \(resuming from step_(\d+)\))")))
      << run1;
  const int stopped_at = std::stoi(resumed_from[1].str());
  EXPECT_GE(stopped_at, 20);
  EXPECT_LT(stopped_at, 60);
  EXPECT_NE(Read(resumed / "out/logs/train_transfer_cube_msact.log")
                .find("stopped at step " + std::to_string(stopped_at) + " of 60"),
            std::string::npos);
  EXPECT_NE(Read(resumed / "run2.log").find("eval transfer_cube/msact/clean (continuing)"),
            std::string::npos)
      << Read(resumed / "run2.log");
  EXPECT_EQ(Results(resumed / "out"), Results(out));

  // A complete run does nothing more; a changed setting is refused, not mixed in.
  ASSERT_EQ(Run(straight), 0);
  EXPECT_EQ(Read(straight / "run1.log").find("stage 2/"), std::string::npos)
      << Read(straight / "run1.log");
  std::ofstream(straight / "protocol.toml") << ToyProtocol(url, "2e-3");
  EXPECT_EQ(Run(straight), 1);
  EXPECT_NE(Read(straight / "run2.log").find("holds results of a different protocol"),
            std::string::npos)
      << Read(straight / "run2.log");
}

}  // namespace
}  // namespace msact::experiment
