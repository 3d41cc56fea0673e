#include "services/stack/process_control.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "tests/common/test_support.h"

namespace msact::stack {
namespace {

namespace fs = std::filesystem;

class StackProcessControlTest : public ::testing::Test {
 protected:
  StackProcessControlTest() : temp_("msact_process_control"), run_dir_(temp_.path() / "run") {
    run_dir_.CreateDirectories();
    fs::create_directories(temp_.path() / "work");
    LaunchSettings settings;
    settings.search_dirs = {"/usr/bin", "/bin"};
    settings.working_dir = (temp_.path() / "work").string();
    settings.environment = {{"PATH", "/usr/bin:/bin"}, {"FROM_STACK", "stack"}};
    dut_ = std::make_unique<PosixProcessControl>(settings, &run_dir_, &DefaultClock());
  }
  ~StackProcessControlTest() override {
    for (const int pid : started_) kill(-pid, SIGKILL);
    while (!dut_->ReapExited().empty()) {
    }
  }

  int Start(const std::string& name, const std::string& script,
            std::map<std::string, std::string> env = {}) {
    ServiceSpec service;
    service.name = name;
    service.argv = {"sh", "-c", script};
    service.env = std::move(env);
    const int pid = dut_->Start(service);
    started_.push_back(pid);
    return pid;
  }
  // Waits up to 10 s for `pid` to be reaped; its exit status.
  std::optional<ExitStatus> Reap(int pid) {
    for (int i = 0; i < 1000; ++i) {
      for (const auto& [exited, status] : dut_->ReapExited()) {
        if (exited == pid) return status;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return std::nullopt;
  }
  std::string Log(const std::string& name) {
    std::ifstream in(run_dir_.ServiceLog(name));
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }

  testing::ScopedTempDir temp_;
  RunDir run_dir_;
  std::unique_ptr<PosixProcessControl> dut_;
  std::vector<int> started_;
};

TEST_F(StackProcessControlTest, ServiceRunsInItsOwnGroupLoggingToItsFile) {
  const int pid =
      Start("sim", "echo out; echo err >&2; pwd; echo $FROM_STACK $OWN; exit 3", {{"OWN", "own"}});
  const std::optional<ExitStatus> status = Reap(pid);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->exit_code, 3);
  const std::string log = Log("sim");
  EXPECT_EQ(log.rfind("---- ", 0), 0u) << log;
  EXPECT_NE(log.find("msact-stack starts sim: sh -c "), std::string::npos) << log;
  EXPECT_NE(log.find("out\nerr\n" + (temp_.path() / "work").string() + "\nstack own\n"),
            std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(run_dir_.ServicePidFile("sim"))) << "removed once reaped";
}

TEST_F(StackProcessControlTest, PidFileAndGroupSignalsReachEveryProcessOfTheService) {
  const int pid = Start("policy", "sleep 30 & sleep 30");
  EXPECT_EQ(getpgid(pid), pid);
  const std::optional<ProcessRecord> record = ReadProcessRecord(run_dir_.ServicePidFile("policy"));
  ASSERT_TRUE(record.has_value());
  EXPECT_EQ(record->pid, pid);
  EXPECT_TRUE(IsAlive(*record));
  EXPECT_TRUE(dut_->GroupAlive(pid));
  dut_->SignalGroup(pid, SIGTERM);
  const std::optional<ExitStatus> status = Reap(pid);
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->signal, SIGTERM);
  // The background sleep got the signal too: the group empties.
  bool gone = false;
  for (int i = 0; i < 500 && !gone; ++i) {
    gone = !dut_->GroupAlive(pid);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(gone);
}

TEST_F(StackProcessControlTest, NoFileDescriptorOfTheSupervisorLeaks) {
  const int fd = open("/dev/null", O_RDONLY);  // not O_CLOEXEC on purpose
  ASSERT_GE(fd, 3);
  const int pid = Start(
      "leak", "test -e /proc/self/fd/" + std::to_string(fd) + " && echo leaked || echo clean");
  ASSERT_TRUE(Reap(pid).has_value());
  close(fd);
  EXPECT_NE(Log("leak").find("clean"), std::string::npos) << Log("leak");
}

TEST_F(StackProcessControlTest, AMissingExecutableIsAnError) {
  ServiceSpec service;
  service.name = "typo";
  service.argv = {"msact-simm"};
  EXPECT_THROW(dut_->Start(service), std::runtime_error);
}

TEST(StackFindExecutableTest, SearchesTheDirectoriesInOrderAndTakesPathsAsGiven) {
  const testing::ScopedTempDir temp("msact_find_executable");
  for (const char* dir : {"bin", "other"}) fs::create_directories(temp.path() / dir);
  for (const char* path : {"bin/msact-sim", "other/msact-sim", "other/msact-policy"}) {
    std::ofstream(temp / path) << "#!/bin/sh\n";
    fs::permissions(temp / path, fs::perms::owner_all);
  }
  std::ofstream(temp / "bin/not-executable") << "x";
  const std::vector<std::string> dirs = {temp / "bin", temp / "other"};
  EXPECT_EQ(FindExecutable("msact-sim", dirs, "/"), temp / "bin/msact-sim");
  EXPECT_EQ(FindExecutable("msact-policy", dirs, "/"), temp / "other/msact-policy");
  EXPECT_EQ(FindExecutable("not-executable", dirs, "/"), std::nullopt);
  EXPECT_EQ(FindExecutable("msact-camera", dirs, "/"), std::nullopt);
  EXPECT_EQ(FindExecutable("bin/msact-sim", {}, temp.path().string()), temp / "bin/msact-sim");
  EXPECT_EQ(FindExecutable((temp / "other/msact-sim"), {}, "/"), temp / "other/msact-sim");
}

}  // namespace
}  // namespace msact::stack
