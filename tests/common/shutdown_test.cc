#include "services/common/shutdown.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

namespace msact {
namespace {

// Signal handlers are process-wide: each case runs in a forked child and reports by exit code.
int InChild(void (*body)()) {
  const pid_t pid = fork();
  if (pid == 0) {
    body();
    _exit(0);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

TEST(ShutdownTest, SigintAndSigtermSetTheFlagInsteadOfKilling) {
  const int status = InChild([] {
    InstallShutdownHandlers();
    if (ShutdownRequested()) _exit(2);
    raise(SIGTERM);
    if (!ShutdownRequested()) _exit(3);
    ClearShutdownRequest();
    if (ShutdownRequested()) _exit(4);
    raise(SIGINT);
    if (!ShutdownRequested()) _exit(5);
  });
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(ShutdownTest, AHangupStopsTheSameWayUnlessItIsIgnoredAsUnderNohup) {
  const int handled = InChild([] {
    InstallShutdownHandlers();
    raise(SIGHUP);
    if (!ShutdownRequested()) _exit(3);
  });
  ASSERT_TRUE(WIFEXITED(handled)) << "killed by signal " << WTERMSIG(handled);
  EXPECT_EQ(WEXITSTATUS(handled), 0);

  const int ignored = InChild([] {
    std::signal(SIGHUP, SIG_IGN);
    InstallShutdownHandlers();
    raise(SIGHUP);
    if (ShutdownRequested()) _exit(3);  // nohup asked for the run to go on
  });
  ASSERT_TRUE(WIFEXITED(ignored)) << "killed by signal " << WTERMSIG(ignored);
  EXPECT_EQ(WEXITSTATUS(ignored), 0);
}

TEST(ShutdownTest, ASignalWhileShuttingDownRestoresTheDefaultSoTheNextOneKills) {
  const int status = InChild([] {
    InstallShutdownHandlers();
    raise(SIGINT);  // asks for shutdown
    raise(SIGINT);  // while shutting down: the default action is back
    if (!ShutdownRequested()) _exit(3);
    raise(SIGINT);  // kills
    _exit(4);
  });
  ASSERT_TRUE(WIFSIGNALED(status)) << "exited with " << WEXITSTATUS(status);
  EXPECT_EQ(WTERMSIG(status), SIGINT);
}

}  // namespace
}  // namespace msact
