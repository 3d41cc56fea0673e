#include "services/stack/run_dir.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "tests/common/test_support.h"

namespace msact::stack {
namespace {

TEST(StackRunDirTest, DefaultFollowsXdgThenHome) {
  EXPECT_EQ(DefaultRunDir("sim-eval", "/x/state", "/home/u"), "/x/state/msact/sim-eval");
  EXPECT_EQ(DefaultRunDir("sim-eval", "", "/home/u"), "/home/u/.local/state/msact/sim-eval");
  EXPECT_THROW(DefaultRunDir("sim-eval", "", ""), RunDirError);
}

TEST(StackRunDirTest, LayoutAndLogRotation) {
  const testing::ScopedTempDir temp("msact_run_dir");
  const RunDir dut(temp.path() / "run");
  dut.CreateDirectories();
  EXPECT_EQ(dut.ServiceLog("sim"), temp.path() / "run/logs/sim.log");
  EXPECT_EQ(dut.ServicePidFile("sim"), temp.path() / "run/pids/sim.pid");
  std::ofstream(dut.ServiceLog("sim")) << "first run\n";
  std::ofstream(dut.SupervisorLog()) << "supervised\n";
  dut.RotateLogs({"sim", "policy"});
  EXPECT_FALSE(std::filesystem::exists(dut.ServiceLog("sim")));
  EXPECT_FALSE(std::filesystem::exists(dut.SupervisorLog()));
  EXPECT_TRUE(std::filesystem::exists(dut.SupervisorLog().string() + ".1"));
  std::ifstream previous(dut.ServiceLog("sim").string() + ".1");
  std::string line;
  std::getline(previous, line);
  EXPECT_EQ(line, "first run");
}

TEST(StackRunDirTest, ProcessRecordsRecognizeTheSameProcessOnly) {
  const testing::ScopedTempDir temp("msact_run_dir");
  const std::optional<ProcessRecord> self = DescribeProcess(getpid());
  ASSERT_TRUE(self.has_value());
  EXPECT_TRUE(IsAlive(*self));
  EXPECT_FALSE(IsAlive(ProcessRecord{self->pid, self->start_ticks + 1})) << "a reused pid";
  WriteProcessRecord(temp / "x.pid", *self);
  const std::optional<ProcessRecord> read = ReadProcessRecord(temp / "x.pid");
  ASSERT_TRUE(read.has_value());
  EXPECT_EQ(read->pid, self->pid);
  EXPECT_EQ(read->start_ticks, self->start_ticks);
  std::ofstream(temp / "bad.pid") << "garbage\n";
  EXPECT_FALSE(ReadProcessRecord(temp / "bad.pid").has_value());
  EXPECT_FALSE(ReadProcessRecord(temp / "missing.pid").has_value());

  const pid_t child = fork();
  if (child == 0) _exit(0);
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_FALSE(DescribeProcess(child).has_value()) << "an ended process";
}

TEST(StackRunDirTest, AProcessGroupIsAliveWhileAMemberRunsAndNotAsAZombie) {
  const pid_t child = fork();
  if (child == 0) {
    setpgid(0, 0);
    pause();
    _exit(0);
  }
  ASSERT_GT(child, 0);
  setpgid(child, child);  // either side may run first
  EXPECT_TRUE(ProcessGroupAlive(child));
  kill(child, SIGKILL);
  // Not reaped yet: a zombie, which counts as ended.
  for (int i = 0; i < 200 && ProcessGroupAlive(child); ++i) usleep(10'000);
  EXPECT_FALSE(ProcessGroupAlive(child));
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_FALSE(ProcessGroupAlive(child));
  EXPECT_FALSE(ProcessGroupAlive(-1));
}

TEST(StackRunDirTest, TheLockMarksTheStackUpUntilItsHolderEnds) {
  const testing::ScopedTempDir temp("msact_run_dir");
  const RunDir dir(temp.path());
  EXPECT_FALSE(RunningSupervisor(dir).has_value());
  {
    SupervisorLock lock(dir);
    lock.WritePid(getpid());
    const std::optional<ProcessRecord> running = RunningSupervisor(dir);
    ASSERT_TRUE(running.has_value());
    EXPECT_EQ(running->pid, getpid());
    try {
      SupervisorLock second(dir);
      FAIL() << "a second lock";
    } catch (const RunDirError& error) {
      EXPECT_NE(std::string(error.what()).find("already up"), std::string::npos);
      EXPECT_NE(std::string(error.what()).find(std::to_string(getpid())), std::string::npos);
    }
  }
  EXPECT_FALSE(RunningSupervisor(dir).has_value()) << "released with its holder";
  SupervisorLock again(dir);
}

}  // namespace
}  // namespace msact::stack
