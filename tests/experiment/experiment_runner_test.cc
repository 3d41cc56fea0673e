// ExperimentRunner's reading of stage directories (status, resume points, adoption) in process;
// experiment_run_test runs the whole runner as a process, killed and resumed.
#include "services/experiment/experiment_runner.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/experiment/protocol_fixture.h"

namespace msact::experiment {
namespace {

namespace fs = std::filesystem;

class ExperimentRunnerTest : public testing::ProtocolFixture {
 protected:
  void SetUp() override {
    ProtocolFixture::SetUp();
    protocol_ = Parse(testing::kProtocol);
  }
  const StageStatus& Status(const std::vector<StageStatus>& all, const std::string& id) {
    for (const StageStatus& s : all) {
      if (s.stage.id == id) return s;
    }
    ADD_FAILURE() << "no stage " << id;
    return all.front();
  }
  // A checkpoint directory; `finished`: with the training state a resume needs.
  static void Checkpoint(const fs::path& run, const std::string& name, bool finished) {
    fs::create_directories(run / "checkpoints" / name);
    if (finished) std::ofstream(run / "checkpoints" / name / "training_state.json") << "{}";
  }
  // A stand-in msact-policy in dir_/bin: `--version` prints a build; any other command makes
  // its --output directory ($out) and runs `body` (shell).
  std::string FakePolicy(const std::string& body) const {
    const fs::path bin = dir_.path() / "bin";
    fs::create_directories(bin);
    std::ofstream(bin / "msact-policy")
        << "#!/bin/sh\n"
           "[ \"$1\" = --version ] && { echo fake; exit 0; }\n"
           "while [ $# -gt 0 ]; do [ \"$1\" = --output ] && out=$2; shift; done\n"
           "mkdir -p \"$out\"\n"
        << body << "\n";
    fs::permissions(bin / "msact-policy", fs::perms::owner_all, fs::perm_options::add);
    return bin.string();
  }
  Protocol protocol_;
};

TEST_F(ExperimentRunnerTest, TrainingResumesFromTheNewestFinishedCheckpoint) {
  const fs::path run = dir_.path() / "run";
  EXPECT_EQ(NewestCheckpoint(run.string()), "");
  Checkpoint(run, "step_00000010", true);
  Checkpoint(run, "step_00000200", true);
  Checkpoint(run, "step_00000030", true);
  Checkpoint(run, "step_00000400", false);             // killed while saving it
  Checkpoint(run, "step_00000500.partial", true);      // still being written
  Checkpoint(run, "step_99999999999999999999", true);  // no step a run writes; beyond int64
  EXPECT_EQ(NewestCheckpoint(run.string()), (run / "checkpoints/step_00000200").string());
}

TEST_F(ExperimentRunnerTest, StatusComesFromEachStagesRecordAndOutputs) {
  std::vector<StageStatus> all = ReadStatus(protocol_);
  ASSERT_FALSE(all.empty());
  for (const StageStatus& s : all) EXPECT_EQ(s.state, StageStatus::State::kPending) << s.stage.id;
  const std::string eval = "eval transfer_cube/act/clean";
  AdoptStage(protocol_, eval, /*complete=*/false);
  const fs::path episodes = fs::path(Status(all, eval).stage.dir) / "episodes";
  fs::create_directories(episodes);
  for (const char* name : {"episode_0.json", "episode_1.json", "episode_2.json.partial"}) {
    std::ofstream(episodes / name) << "{}";
  }
  all = ReadStatus(protocol_);
  EXPECT_EQ(Status(all, eval).state, StageStatus::State::kStarted);
  EXPECT_EQ(Status(all, eval).done, 2);
  EXPECT_EQ(Status(all, eval).total, 3);
  AdoptStage(protocol_, eval, /*complete=*/true);
  all = ReadStatus(protocol_);
  EXPECT_EQ(Status(all, eval).state, StageStatus::State::kComplete);
  EXPECT_EQ(Status(all, eval).done, 3);
  EXPECT_EQ(Status(all, eval).build, "adopted");
  EXPECT_STREQ(StageStateName(StageStatus::State::kComplete), "complete");
}

TEST_F(ExperimentRunnerTest, OutputsNoRecordVouchesForAreNeverTakenAsResults) {
  const std::vector<StageStatus> all = ReadStatus(protocol_);
  const fs::path demos = Status(all, "demos transfer_cube").stage.dir;
  fs::create_directories(demos);
  std::ofstream(demos / "episode_0.hdf5") << "recorded by someone else";
  try {
    ReadStatus(protocol_);
    FAIL() << "took unvouched files";
  } catch (const ProtocolError& error) {
    EXPECT_NE(std::string(error.what()).find("no stage.json"), std::string::npos) << error.what();
  }
  EXPECT_THROW(AdoptStage(protocol_, "train nowhere/act", true), ProtocolError);
  // Adopting says they are the protocol's own: then they count.
  AdoptStage(protocol_, "demos transfer_cube", false);
  EXPECT_EQ(Status(ReadStatus(protocol_), "demos transfer_cube").state,
            StageStatus::State::kStarted);
}

// A training that exits kExitStopped was stopped with its steps kept, by whoever signalled it:
// the runner stops too, without calling the stage failed.
TEST_F(ExperimentRunnerTest, ATrainingThatWasStoppedStopsTheRunWithoutFailingIt) {
  AdoptStage(protocol_, "demos transfer_cube", /*complete=*/true);
  ExperimentRunner runner(protocol_, {FakePolicy("exit 3"), "udpm://239.255.76.67:7690"});
  EXPECT_FALSE(runner.Run([] { return false; }));
  EXPECT_EQ(Status(ReadStatus(protocol_), "train transfer_cube/act").state,
            StageStatus::State::kStarted);
}

// Asked to stop, the runner lets the training end its step; one that ended its last step
// meanwhile (final/ written, exit 0) is complete, and no later stage starts.
TEST_F(ExperimentRunnerTest, AStageThatCompletesWhileStoppingCountsAsComplete) {
  AdoptStage(protocol_, "demos transfer_cube", /*complete=*/true);
  const std::string bin = FakePolicy(
      "trap 'mkdir -p \"$out/final\" && echo {} > \"$out/final/config.json\"; exit 0' TERM\n"
      "touch \"$out/started\"\n"
      "while :; do sleep 0.05; done");
  const fs::path train_dir = Status(ReadStatus(protocol_), "train transfer_cube/act").stage.dir;
  ExperimentRunner runner(protocol_, {bin, "udpm://239.255.76.67:7690"});
  EXPECT_FALSE(runner.Run([&] { return fs::exists(train_dir / "started"); }));
  const std::vector<StageStatus> all = ReadStatus(protocol_);
  EXPECT_EQ(Status(all, "train transfer_cube/act").state, StageStatus::State::kComplete);
  EXPECT_EQ(Status(all, "eval transfer_cube/act/clean").state, StageStatus::State::kPending);
}

}  // namespace
}  // namespace msact::experiment
