// Tests services/stack/status_command.cc: `msact-stack status` (RunStatus, declared in app.h).
// On memq:// the command hears no other node, so these tests are about what it finds on this
// host (pid files, the supervisor's lock and URL); stack_up_test shows live heartbeats.
#include "services/stack/app.h"

#include <unistd.h>

#include <fstream>

#include "services/stack/run_dir.h"
#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

class StackStatusCommandTest : public StackCommandsTest {
 protected:
  std::string Status(const StackTarget& target, int* code) {
    StatusOptions options;
    options.target = target;
    options.once = true;
    options.wait_s = 0.2;
    return Printed([&] { return RunStatus(env_, options); }, code);
  }
};

TEST_F(StackStatusCommandTest, StatusOnceReportsSilentServicesAsUnhealthy) {
  int code = -1;
  const std::string out = Status(Target(), &code);
  EXPECT_EQ(code, 1) << "no service heartbeats";
  EXPECT_TRUE(Contains(out, "stack tiny on memq://")) << out;
  EXPECT_TRUE(Contains(out, "supervisor on testhost: not running")) << out;
  EXPECT_TRUE(Contains(out, "first")) << out;
  EXPECT_TRUE(Contains(out, "second")) << out;
}

TEST_F(StackStatusCommandTest, ARoleShowsOnlyItsServices) {
  int code = -1;
  const std::string out = Status(Target("gpu-host"), &code);
  EXPECT_EQ(code, 1);
  EXPECT_TRUE(Contains(out, "\nsecond  ")) << out;
  EXPECT_FALSE(Contains(out, "first")) << out;
}

// A service that publishes no heartbeat counts as healthy while its process runs here.
TEST_F(StackStatusCommandTest, AServiceWithoutHeartbeatIsHealthyWhileItsProcessRuns) {
  WriteStack("quiet",
             "[stack]\nlcm_url = \"memq://\"\n"
             "[[service]]\nname = \"quiet\"\ncommand = \"sleep 30\"\nheartbeat = \"\"\n");
  int code = -1;
  std::string out = Status(Target("", "quiet"), &code);
  EXPECT_EQ(code, 1) << "not running: " << out;
  const int pid = StartService("quiet", "quiet");
  ASSERT_GT(pid, 0);
  out = Status(Target("", "quiet"), &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_TRUE(Contains(out, "(no heartbeat)")) << out;
  EXPECT_TRUE(Contains(out, "  " + std::to_string(pid) + "  ")) << out;
}

// While a supervisor holds the run directory, status listens where it said it runs (its lcm_url
// file), not where the stack file points; --lcm-url overrides both.
TEST_F(StackStatusCommandTest, ARunningSupervisorsUrlWinsOverTheStackFilesAndTheFlagOverBoth) {
  WriteStack("far",
             "[stack]\nlcm_url = \"udpm://239.255.76.67:7699?ttl=0\"\n"
             "[[service]]\nname = \"sim\"\ncommand = \"sleep 30\"\n");
  StackTarget target = Target("", "far");
  target.lcm_url = "memq://";
  int code = -1;
  std::string out = Status(target, &code);
  EXPECT_TRUE(Contains(out, "stack far on memq://; supervisor on testhost: not running")) << out;

  const RunDir dir(dir_ / "run");
  dir.CreateDirectories();
  SupervisorLock supervisor(dir);
  supervisor.WritePid(getpid());
  std::ofstream(dir.LcmUrlFile()) << "memq://\n";
  out = Status(Target("", "far"), &code);
  EXPECT_EQ(code, 1);
  EXPECT_TRUE(Contains(
      out, "stack far on memq://; supervisor on testhost: pid " + std::to_string(getpid()) + "\n"))
      << out;
}

}  // namespace
}  // namespace msact::stack::testing
