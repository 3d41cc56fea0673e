// Tests services/stack/down_command.cc: `msact-stack down` (RunDown, declared in app.h).
#include "services/stack/app.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "services/stack/run_dir.h"
#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

namespace fs = std::filesystem;

TEST_F(StackCommandsTest, DownWithNothingRunningSaysSo) {
  DownOptions options;
  options.target = Target();
  int code = -1;
  const std::string out = Printed([&] { return RunDown(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Contains(out, "tiny is not up on this host")) << out;
}

// A supervisor killed outright leaves its services running: `down` stops them itself, the last
// started first, and removes their pid files.
TEST_F(StackCommandsTest, DownStopsServicesLeftWithoutASupervisorInReverseOrder) {
  const int first = StartService("first");
  const int second = StartService("second");
  ASSERT_GT(first, 0);
  ASSERT_GT(second, 0);
  const RunDir dir(dir_ / "run");
  ASSERT_TRUE(fs::exists(dir.ServicePidFile("first")));
  DownOptions options;
  options.target = Target();
  int code = -1;
  const std::string out = Printed([&] { return RunDown(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  const std::string first_line =
      "first: running without its supervisor (pid " + std::to_string(first) + "): SIGTERM";
  const std::string second_line =
      "second: running without its supervisor (pid " + std::to_string(second) + "): SIGTERM";
  EXPECT_TRUE(Contains(out, first_line)) << out;
  EXPECT_TRUE(Contains(out, second_line)) << out;
  EXPECT_LT(out.find(second_line), out.find(first_line)) << out;
  EXPECT_TRUE(Contains(out, "tiny is down")) << out;
  EXPECT_FALSE(fs::exists(dir.ServicePidFile("first")));
  EXPECT_FALSE(fs::exists(dir.ServicePidFile("second")));
  EXPECT_FALSE(ProcessGroupAlive(first));
  EXPECT_FALSE(ProcessGroupAlive(second));
  const std::optional<ExitStatus> ended = Reap(first);
  ASSERT_TRUE(ended.has_value());
  EXPECT_EQ(ended->signal, SIGTERM);
}

// A service that ignores SIGTERM gets SIGKILL once its stop_timeout_s is over.
TEST_F(StackCommandsTest, DownKillsAServiceThatOutlastsItsStopTimeout) {
  WriteStack("stubborn", R"([[service]]
name = "stubborn"
command = ["sh", "-c", "trap '' TERM; sleep 30"]
stop_timeout_s = 0.3
)");
  const int pid = StartService("stubborn", "stubborn");
  ASSERT_GT(pid, 0);
  // The shell must have set its trap before it is signalled.
  const auto ignores_sigterm = [pid] {
    const std::string status = ReadFile("/proc/" + std::to_string(pid) + "/status");
    const size_t at = status.find("SigIgn:");
    return at != std::string::npos &&
           (std::stoull(status.substr(at + 7), nullptr, 16) & (1ull << (SIGTERM - 1))) != 0;
  };
  ASSERT_TRUE(WaitUntil(ignores_sigterm, 10));
  DownOptions options;
  options.target = Target("", "stubborn");
  const std::string out = Printed([&] { return RunDown(env_, options); });
  EXPECT_TRUE(Contains(out, "stubborn: running without its supervisor")) << out;
  EXPECT_TRUE(Contains(out, "stubborn: still running after 0.3 s: SIGKILL")) << out;
  EXPECT_TRUE(Contains(out, "stubborn is down")) << out;
  const std::optional<ExitStatus> ended = Reap(pid);
  ASSERT_TRUE(ended.has_value());
  EXPECT_EQ(ended->signal, SIGKILL);
}

// A pid file whose process is gone, or whose pid now belongs to another process (another start
// time), is removed without signalling anything.
TEST_F(StackCommandsTest, DownNeverSignalsAProcessThatOnlyReusedARecordedPid) {
  const int other = StartService("second");
  ASSERT_GT(other, 0);
  const RunDir dir(dir_ / "run");
  const std::optional<ProcessRecord> record = DescribeProcess(other);
  ASSERT_TRUE(record.has_value());
  WriteProcessRecord(dir.ServicePidFile("second"), {other, record->start_ticks + 1});
  WriteProcessRecord(dir.ServicePidFile("first"), {999'999'999, 1});
  DownOptions options;
  options.target = Target();
  const std::string out = Printed([&] { return RunDown(env_, options); });
  EXPECT_TRUE(Contains(out, "tiny is not up on this host")) << out;
  EXPECT_FALSE(fs::exists(dir.ServicePidFile("first")));
  EXPECT_FALSE(fs::exists(dir.ServicePidFile("second")));
  EXPECT_TRUE(IsAlive(*record)) << "the unrelated process was signalled";
}

// A process that holds the run directory's lock as a supervisor does, and on SIGTERM writes a
// last line to the supervisor log and exits (or, with `ignore_sigterm`, ignores it). Returns
// its pid once it holds the lock.
int g_supervisor_log_fd = -1;

pid_t ForkSupervisor(const RunDir& dir, bool ignore_sigterm) {
  int ready[2];
  if (pipe(ready) != 0) return -1;
  const pid_t child = fork();
  if (child == 0) {
    close(ready[0]);
    SupervisorLock lock(dir);
    lock.WritePid(getpid());
    g_supervisor_log_fd = open(dir.SupervisorLog().c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (ignore_sigterm) {
      signal(SIGTERM, SIG_IGN);
    } else {
      signal(SIGTERM, [](int) {
        const char line[] = "stack tiny stopped\n";
        if (write(g_supervisor_log_fd, line, std::strlen(line)) < 0) _exit(2);
        _exit(0);
      });
    }
    if (write(ready[1], "x", 1) != 1) _exit(3);
    for (;;) pause();
  }
  close(ready[1]);
  char byte = 0;
  const bool holds_lock = child > 0 && read(ready[0], &byte, 1) == 1;
  close(ready[0]);
  return holds_lock ? child : -1;
}

TEST_F(StackCommandsTest, DownStopsTheSupervisorAndRelaysWhatItLogsWhileStopping) {
  const RunDir dir(dir_ / "run");
  dir.CreateDirectories();
  std::ofstream(dir.SupervisorLog()) << "an older line\n";
  const pid_t supervisor = ForkSupervisor(dir, /*ignore_sigterm=*/false);
  ASSERT_GT(supervisor, 0);
  DownOptions options;
  options.target = Target();
  int code = -1;
  const std::string out = Printed([&] { return RunDown(env_, options); }, &code);
  int status = 0;
  ASSERT_EQ(waitpid(supervisor, &status, 0), supervisor);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "ended by its SIGTERM handler";
  EXPECT_TRUE(Contains(out, "stopping tiny (supervisor pid " + std::to_string(supervisor) + ")"))
      << out;
  EXPECT_TRUE(Contains(out, "  stack tiny stopped\n")) << out;
  EXPECT_FALSE(Contains(out, "an older line")) << "only what the supervisor logs while stopping";
  EXPECT_FALSE(Contains(out, "SIGKILL")) << out;
  EXPECT_TRUE(Contains(out, "tiny is down")) << out;
}

TEST_F(StackCommandsTest, DownKillsASupervisorThatDoesNotFinishWithinTheTimeout) {
  const RunDir dir(dir_ / "run");
  dir.CreateDirectories();
  const pid_t supervisor = ForkSupervisor(dir, /*ignore_sigterm=*/true);
  ASSERT_GT(supervisor, 0);
  DownOptions options;
  options.target = Target();
  options.timeout_s = 1;
  const std::string out = Printed([&] { return RunDown(env_, options); });
  int status = 0;
  ASSERT_EQ(waitpid(supervisor, &status, 0), supervisor);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  EXPECT_TRUE(Contains(out, "the supervisor did not finish within 1 s: SIGKILL")) << out;
  EXPECT_TRUE(Contains(out, "tiny is down")) << out;
}

}  // namespace
}  // namespace msact::stack::testing
