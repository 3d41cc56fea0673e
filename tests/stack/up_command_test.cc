// Tests services/stack/up_command.cc: `msact-stack up` (RunUp, declared in app.h) in process;
// stack_up_test runs the msact-stack executable with real services and heartbeats.
#include "services/stack/app.h"

#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <future>

#include "services/common/shutdown.h"
#include "services/stack/run_dir.h"
#include "services/stack/stack_file.h"
#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

namespace fs = std::filesystem;

TEST_F(StackCommandsTest, UpDryRunPrintsTheCommandsAndStartsNothing) {
  UpOptions options;
  options.target = Target("control-pc");
  options.dry_run = true;
  int code = -1;
  const std::string out = Printed([&] { return RunUp(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Contains(out, "stack tiny on memq://")) << out;
  EXPECT_TRUE(Contains(out, "first [control-pc")) << out;
  EXPECT_FALSE(Contains(out, "second")) << "another role's service";
  EXPECT_FALSE(fs::exists(dir_ / "run")) << "a dry run creates nothing";
}

TEST_F(StackCommandsTest, UpDryRunShowsEachServicesHeartbeatAndRestartPolicyInStartOrder) {
  WriteStack("jobs", R"([[service]]
name = "worker"
command = "sleep 5"
[[service]]
name = "once"
command = ["sleep", "1"]
heartbeat = ""
restart = "on-failure"
)");
  UpOptions options;
  options.target = Target("", "jobs");
  options.target.lcm_url = "memq://";
  options.dry_run = true;
  const std::string out = Printed([&] { return RunUp(env_, options); });
  EXPECT_EQ(out, "stack jobs on memq://, run directory " + (dir_ / "run") +
                     "\n"
                     "  worker [any, heartbeat sleep, restart always]: sleep 5\n"
                     "  once [any, heartbeat none, restart on-failure]: sleep 1\n");
}

TEST_F(StackCommandsTest, UpRefusesACommandThatNamesNoExecutable) {
  std::ofstream(dir_ / "stacks/tiny.toml", std::ios::app)
      << "\n[[service]]\nname = \"third\"\ncommand = \"msact-nonexistent --flag\"\n";
  UpOptions options;
  options.target = Target();
  try {
    RunUp(env_, options);
    FAIL() << "no error";
  } catch (const StackError& error) {
    EXPECT_TRUE(Contains(error.what(), "'msact-nonexistent' not found")) << error.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "run/supervisor.pid"));
}

TEST_F(StackCommandsTest, UpRefusesARoleWithoutServicesAndAServiceWithAnUnsetVariable) {
  WriteStack("control",
             "[[service]]\nname = \"sim\"\nrole = \"control-pc\"\n"
             "command = \"sleep ${MSACT_TEST_UNSET_SECONDS}\"\n");
  UpOptions options;
  options.target = Target("gpu-host", "control");
  try {
    RunUp(env_, options);
    FAIL() << "up with no services";
  } catch (const StackError& error) {
    EXPECT_TRUE(Contains(error.what(), "stack control has no services for role gpu-host"))
        << error.what();
  }
  options.target = Target("control-pc", "control");
  try {
    RunUp(env_, options);
    FAIL() << "up with an unset variable";
  } catch (const StackFileError& error) {
    EXPECT_TRUE(Contains(error.what(), "MSACT_TEST_UNSET_SECONDS")) << error.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "run")) << "refused before anything is created";
}

// A second `up` where a stack is up already starts nothing and leaves the running stack's logs
// where they are (no rotation).
TEST_F(StackCommandsTest, UpWhereTheStackIsAlreadyUpIsRefusedAndRotatesNoLog) {
  const RunDir dir(dir_ / "run");
  dir.CreateDirectories();
  SupervisorLock running(dir);
  running.WritePid(getpid());
  std::ofstream(dir.SupervisorLog()) << "the running supervisor's log\n";
  UpOptions options;
  options.target = Target();
  try {
    RunUp(env_, options);
    FAIL() << "a second up";
  } catch (const RunDirError& error) {
    EXPECT_TRUE(Contains(error.what(), "already up")) << error.what();
    EXPECT_TRUE(Contains(error.what(), std::to_string(getpid()))) << error.what();
  }
  EXPECT_EQ(ReadFile(dir.SupervisorLog()), "the running supervisor's log\n");
  EXPECT_FALSE(fs::exists(dir.SupervisorLog().string() + ".1"));
  EXPECT_FALSE(fs::exists(dir.ServicePidFile("first")));
}

// `up` in the foreground: takes the run directory's lock, rotates the previous run's logs,
// records the URL, starts this role's services and supervises them until SIGTERM, then stops
// them and releases everything.
TEST_F(StackCommandsTest, UpSupervisesThisRolesServicesUntilSigtermThenStopsThem) {
  const RunDir dir(dir_ / "run");
  dir.CreateDirectories();
  std::ofstream(dir.SupervisorLog()) << "previous run\n";
  // RunUp adds a file sink to the default logger and installs the shutdown handlers: both are
  // put back afterwards.
  const std::vector<spdlog::sink_ptr> sinks = spdlog::default_logger()->sinks();
  struct sigaction old_term {
  }, old_int{};
  sigaction(SIGTERM, nullptr, &old_term);
  sigaction(SIGINT, nullptr, &old_int);

  UpOptions options;
  options.target = Target("control-pc");
  std::future<int> up = std::async(std::launch::async, [&] { return RunUp(env_, options); });
  const bool started = WaitUntil(
      [&] {
        const std::optional<ProcessRecord> first = ReadProcessRecord(dir.ServicePidFile("first"));
        return first && IsAlive(*first);
      },
      20);
  const std::optional<ProcessRecord> supervisor = RunningSupervisor(dir);
  const std::optional<ProcessRecord> first = ReadProcessRecord(dir.ServicePidFile("first"));
  const std::string url = ReadFile(dir.LcmUrlFile());
  // What Ctrl-C or systemd sends the supervisor. The handlers are installed once more first, so
  // that the signal cannot end the test process should `up` have failed before installing them.
  InstallShutdownHandlers();
  kill(getpid(), SIGTERM);
  const bool returned = up.wait_for(std::chrono::seconds(30)) == std::future_status::ready;
  ASSERT_TRUE(returned) << "up did not stop";
  const int code = up.get();
  ClearShutdownRequest();
  sigaction(SIGTERM, &old_term, nullptr);
  sigaction(SIGINT, &old_int, nullptr);
  spdlog::default_logger()->sinks() = sinks;

  ASSERT_TRUE(started) << ReadFile(dir.SupervisorLog());
  EXPECT_EQ(code, 0);
  ASSERT_TRUE(supervisor.has_value()) << "the lock is held while up runs";
  EXPECT_EQ(supervisor->pid, getpid());
  EXPECT_EQ(url, "memq://\n");
  EXPECT_FALSE(fs::exists(dir.ServicePidFile("second"))) << "another role's service";
  ASSERT_TRUE(first.has_value());
  EXPECT_FALSE(IsAlive(*first)) << "the service is stopped";
  EXPECT_FALSE(fs::exists(dir.ServicePidFile("first")));
  EXPECT_FALSE(RunningSupervisor(dir).has_value()) << "the lock is released";
  EXPECT_EQ(ReadFile(dir.SupervisorLog().string() + ".1"), "previous run\n");
  const std::string log = ReadFile(dir.SupervisorLog());
  EXPECT_TRUE(
      Contains(log, "up tiny as control-pc on memq://, run directory " + dir.root().string()))
      << log;
  EXPECT_TRUE(Contains(log, "first: SIGTERM (pid " + std::to_string(first->pid) + ")")) << log;
  EXPECT_TRUE(Contains(log, "stack tiny stopped")) << log;
  EXPECT_FALSE(Contains(log, "previous run")) << log;
  EXPECT_TRUE(Contains(ReadFile(dir.ServiceLog("first")), "msact-stack starts first: sleep 7"))
      << "the service's log starts with its command line";
}

}  // namespace
}  // namespace msact::stack::testing
