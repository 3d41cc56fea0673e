#include "services/experiment/child_process.h"

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "tests/common/test_support.h"

namespace msact::experiment {
namespace {

std::string Read(const std::filesystem::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(ChildProcessTest, RunsWithItsOutputAppendedToTheLogAndReportsTheExitCode) {
  msact::testing::ScopedTempDir dir("msact_child");
  const std::string log = (dir.path() / "child.log").string();
  std::ofstream(log) << "earlier\n";
  ChildProcess child({"/bin/sh", "-c", "echo out; echo err >&2; exit 3"}, log);
  EXPECT_EQ(child.Wait(), 3);
  EXPECT_FALSE(child.Running());
  EXPECT_EQ(Read(log), "earlier\nout\nerr\n");
}

TEST(ChildProcessTest, StopTerminatesAndEscalatesToKill) {
  msact::testing::ScopedTempDir dir("msact_child");
  ChildProcess polite({"/bin/sleep", "30"}, (dir.path() / "a.log").string());
  EXPECT_TRUE(polite.Running());
  EXPECT_EQ(polite.Stop(), 128 + SIGTERM);
  // One that ignores SIGTERM is killed after the stop timeout.
  ChildProcess stubborn({"/bin/sh", "-c", "trap '' TERM; sleep 30 & wait; sleep 30"},
                        (dir.path() / "b.log").string(), 300);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the trap be set
  EXPECT_EQ(stubborn.Stop(), 128 + SIGKILL);
}

TEST(ChildProcessTest, AMissingProgramIsAnErrorNotAChild) {
  msact::testing::ScopedTempDir dir("msact_child");
  EXPECT_THROW(ChildProcess({"/no/such/program"}, (dir.path() / "c.log").string()),
               std::runtime_error);
  EXPECT_THROW(ChildProcess({"/bin/true"}, (dir.path() / "missing/dir/c.log").string()),
               std::runtime_error);
}

TEST(ChildProcessTest, BinaryBuildIsWhatTheProgramsVersionFlagPrints) {
  testing::ScopedTempDir dir("msact_binary_build");
  const std::string program = (dir.path() / "it's a program").string();
  std::ofstream(program) << "#!/bin/sh\n[ \"$1\" = --version ] && echo 1b182e9-dirty\n";
  std::filesystem::permissions(program, std::filesystem::perms::owner_all);
  EXPECT_EQ(BinaryBuild(program), "1b182e9-dirty");
  std::ofstream(program) << "#!/bin/sh\nexit 3\n";
  EXPECT_EQ(BinaryBuild(program), "unknown");
  EXPECT_EQ(BinaryBuild((dir.path() / "absent").string()), "unknown");
}

}  // namespace
}  // namespace msact::experiment
