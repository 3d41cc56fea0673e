// msact-stack as the user runs it: `up` starts a stack, reports every heartbeat, restarts a
// service killed with SIGKILL (and reports it), and `down` leaves no process behind; a
// detached stack is found by status, logs and down, also after its supervisor was killed.
#include <gtest/gtest.h>
#include <signal.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "services/stack/run_dir.h"
#include "tests/stack/stack_test_support.h"

namespace msact::stack {
namespace {

namespace fs = std::filesystem;
using msact::testing::ScopedTempDir;
using msact::testing::SpawnProcess;
using msact::testing::UniqueUdpmUrl;
using msact::testing::WaitProcess;
using testing::Contains;
using testing::GroupGone;
using testing::ProcessGone;
using testing::ReadFile;
using testing::RunCaptured;
using testing::WaitUntil;

constexpr int kUdpmBasePort = 60000;

int PidIn(const fs::path& pid_file) {
  const std::optional<ProcessRecord> record = ReadProcessRecord(pid_file);
  return record ? record->pid : -1;
}

class StackUpTest : public ::testing::Test {
 protected:
  StackUpTest() : temp_("msact_stack_up"), run_dir_(temp_.path() / "stack-run") {}

  // Runs `msact-stack ARGS...` to its end; its exit code, with the output in `output_`.
  int Stack(std::vector<std::string> args) {
    args.insert(args.begin(), MSACT_STACK_BINARY);
    return RunCaptured(args, temp_ / "output.txt", &output_);
  }
  std::string SupervisorLog() const { return ReadFile(run_dir_.SupervisorLog()); }

  ScopedTempDir temp_;
  RunDir run_dir_;
  std::string output_;
};

TEST_F(StackUpTest, SimEvalReportsEveryHeartbeatSurvivesAKilledServiceAndLeavesNothingBehind) {
  // The shipped stack file, unchanged: its variables fit it to the tiny checkpoint.
  testing::FitSimEvalToTinyCheckpoint(temp_.path(), MSACT_SIM_BINARY, MSACT_POLICY_BINARY);
  if (HasFailure()) return;
  const std::string url = UniqueUdpmUrl(kUdpmBasePort);
  const std::string run_dir = run_dir_.root().string();
  const testing::StackCleanup cleanup(MSACT_STACK_BINARY, "sim-eval", run_dir, temp_ / "down.txt");
  const pid_t up =
      SpawnProcess({MSACT_STACK_BINARY, "up", "sim-eval", "--run-dir", run_dir, "--lcm-url", url});
  ASSERT_GT(up, 0);

  ASSERT_TRUE(WaitUntil([&] { return Contains(SupervisorLog(), "startup: "); }, 90))
      << SupervisorLog();
  const std::string started = SupervisorLog();
  EXPECT_TRUE(Contains(started, "startup: 3 of 3 services report heartbeats")) << started;
  EXPECT_TRUE(Contains(started, "sim: heartbeat RUNNING after")) << started;
  EXPECT_TRUE(Contains(started, "policy: heartbeat RUNNING after")) << started;
  EXPECT_TRUE(Contains(started, "viewer: heartbeat RUNNING after")) << started;

  EXPECT_EQ(Stack({"status", "sim-eval", "--run-dir", run_dir, "--once"}), 0) << output_;
  EXPECT_TRUE(Contains(output_, "supervisor on ")) << output_;
  EXPECT_TRUE(Contains(output_, "RUNNING")) << output_;

  const int supervisor = PidIn(run_dir_.SupervisorPidFile());
  const int policy = PidIn(run_dir_.ServicePidFile("policy"));
  const int sim = PidIn(run_dir_.ServicePidFile("sim"));
  EXPECT_EQ(supervisor, up);
  ASSERT_GT(policy, 0);
  ASSERT_GT(sim, 0);

  ASSERT_EQ(kill(sim, SIGKILL), 0);
  ASSERT_TRUE(WaitUntil(
      [&] { return Contains(SupervisorLog(), "sim: heartbeat RUNNING again after restart 1"); },
      60))
      << SupervisorLog();
  EXPECT_TRUE(Contains(SupervisorLog(), "sim: exited (killed by signal 9 (Killed))"))
      << SupervisorLog();
  EXPECT_TRUE(Contains(SupervisorLog(), "sim: restarted (pid ")) << SupervisorLog();
  const int restarted_sim = PidIn(run_dir_.ServicePidFile("sim"));
  EXPECT_GT(restarted_sim, 0);
  EXPECT_NE(restarted_sim, sim);
  EXPECT_EQ(PidIn(run_dir_.ServicePidFile("policy")), policy) << "the policy ran on";

  EXPECT_EQ(Stack({"logs", "sim-eval", "sim", "--run-dir", run_dir, "-n", "-1"}), 0) << output_;
  EXPECT_TRUE(Contains(output_, "msact-stack starts sim: msact-sim run")) << output_;
  EXPECT_EQ(Stack({"status", "sim-eval", "--run-dir", run_dir, "--once"}), 0) << output_;
  EXPECT_TRUE(Contains(output_, "RESTARTS")) << output_;

  EXPECT_EQ(Stack({"down", "sim-eval", "--run-dir", run_dir}), 0) << output_;
  EXPECT_TRUE(Contains(output_, "policy: SIGTERM")) << output_;
  EXPECT_TRUE(Contains(output_, "sim-eval is down")) << output_;
  EXPECT_EQ(WaitProcess(up), 0);
  for (const int pid : {sim, restarted_sim, policy, supervisor}) {
    EXPECT_TRUE(ProcessGone(pid)) << "pid " << pid << " is left behind";
  }
  for (const int group : {restarted_sim, policy}) {
    EXPECT_TRUE(GroupGone(group)) << "process group " << group << " is left behind";
  }
  EXPECT_FALSE(fs::exists(run_dir_.ServicePidFile("sim")));
  EXPECT_FALSE(fs::exists(run_dir_.ServicePidFile("policy")));
  const std::string stopped = SupervisorLog();
  // Last started first: the policy stops before the sim.
  EXPECT_LT(stopped.find("policy: SIGTERM"), stopped.find("sim: SIGTERM")) << stopped;
}

TEST_F(StackUpTest, DetachedStackIsFoundByStatusLogsAndDownEvenWithoutItsSupervisor) {
  const std::string stack = temp_ / "mini.toml";
  std::ofstream(stack) << R"([stack]
description = "one realtime sim"
[[service]]
name = "sim"
command = "msact-sim run --mode realtime --cameras top --image 48x64"
)";
  const std::string url = UniqueUdpmUrl(kUdpmBasePort);
  const std::string run_dir = run_dir_.root().string();
  const testing::StackCleanup cleanup(MSACT_STACK_BINARY, stack, run_dir, temp_ / "down.txt");
  const std::vector<std::string> where = {"--run-dir", run_dir, "--lcm-url", url};
  auto with = [&where](std::vector<std::string> args) {
    args.insert(args.end(), where.begin(), where.end());
    return args;
  };

  ASSERT_EQ(Stack(with({"up", stack, "--detach"})), 0) << output_;
  EXPECT_TRUE(Contains(output_, "sim: heartbeat RUNNING after")) << output_;
  EXPECT_TRUE(Contains(output_, "startup: 1 of 1 services report heartbeats")) << output_;
  EXPECT_TRUE(Contains(output_, "mini is up (supervisor pid ")) << output_;
  const int supervisor = PidIn(run_dir_.SupervisorPidFile());
  const int sim = PidIn(run_dir_.ServicePidFile("sim"));
  ASSERT_GT(supervisor, 0);
  ASSERT_GT(sim, 0);

  EXPECT_EQ(Stack(with({"up", stack, "--detach"})), 1);
  EXPECT_TRUE(Contains(output_, "already up")) << output_;
  EXPECT_EQ(Stack(with({"status", stack, "--once"})), 0) << output_;
  EXPECT_TRUE(Contains(output_, "sim      any   ")) << output_;
  EXPECT_EQ(Stack({"logs", stack, "--run-dir", run_dir}), 0) << output_;
  EXPECT_TRUE(Contains(output_, "==> supervisor")) << output_;
  EXPECT_TRUE(Contains(output_, "running transfer_cube in realtime mode")) << output_;

  // A supervisor killed outright leaves its service running: `down` still finds and stops it.
  ASSERT_EQ(kill(supervisor, SIGKILL), 0);
  ASSERT_TRUE(WaitUntil([&] { return ProcessGone(supervisor); }, 10));
  EXPECT_FALSE(ProcessGone(sim));
  EXPECT_EQ(Stack(with({"down", stack})), 0) << output_;
  EXPECT_TRUE(Contains(output_, "sim: running without its supervisor")) << output_;
  EXPECT_TRUE(ProcessGone(sim));
  EXPECT_TRUE(GroupGone(sim));
  EXPECT_EQ(Stack(with({"status", stack, "--once", "--wait", "1.5s"})), 1) << output_;
  EXPECT_TRUE(Contains(output_, "not running")) << output_;
  EXPECT_EQ(Stack(with({"down", stack})), 0) << output_;
  EXPECT_TRUE(Contains(output_, "mini is not up on this host")) << output_;
}

TEST_F(StackUpTest, ACommandThatNamesNoExecutableFailsBeforeAnythingStarts) {
  const std::string stack = temp_ / "typo.toml";
  std::ofstream(stack) << "[[service]]\nname = \"sim\"\ncommand = \"msact-simm run\"\n";
  EXPECT_EQ(Stack({"up", stack, "--run-dir", run_dir_.root().string()}), 1);
  EXPECT_TRUE(Contains(output_, "typo.toml:1: service 'sim': command: 'msact-simm' not found in"))
      << output_;
  EXPECT_FALSE(fs::exists(run_dir_.SupervisorPidFile()));
  EXPECT_EQ(Stack({"up", "no-such-stack", "--run-dir", run_dir_.root().string()}), 1);
  EXPECT_TRUE(Contains(output_, "no stack 'no-such-stack'")) << output_;
  EXPECT_TRUE(Contains(output_, "sim-eval")) << "lists the shipped stacks: " << output_;
}

}  // namespace
}  // namespace msact::stack
