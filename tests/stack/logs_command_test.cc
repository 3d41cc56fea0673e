// Tests services/stack/logs_command.cc: `msact-stack logs` (RunLogs, declared in app.h).
#include "services/stack/app.h"

#include <fstream>

#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

class StackLogsCommandTest : public StackCommandsTest {
 protected:
  StackLogsCommandTest() : loaded_(Load(env_, Target())) {
    loaded_.run_dir.CreateDirectories();
    std::ofstream(loaded_.run_dir.ServiceLog("first")) << "one\ntwo\nthree\n";
    std::ofstream(loaded_.run_dir.SupervisorLog()) << "supervisor line\n";
  }
  std::string Logs(const std::string& service, int lines, const std::string& role = "") {
    LogsOptions options;
    options.target = Target(role);
    options.service = service;
    options.lines = lines;
    int code = -1;
    const std::string out = Printed([&] { return RunLogs(env_, options); }, &code);
    EXPECT_EQ(code, 0);
    return out;
  }

  LoadedStack loaded_;
};

TEST_F(StackLogsCommandTest, LogsPrintsTheLastLinesOfEachLogAndRefusesAnUnknownService) {
  std::string out = Logs("first", 2);
  EXPECT_EQ(out, "two\nthree\n");
  out = Logs("", 2);
  EXPECT_TRUE(Contains(out, "==> supervisor")) << out;
  EXPECT_TRUE(Contains(out, "supervisor line")) << out;
  EXPECT_TRUE(Contains(out, "==> first")) << out;
  LogsOptions options;
  options.target = Target();
  options.service = "third";
  EXPECT_THROW(RunLogs(env_, options), StackError);
}

TEST_F(StackLogsCommandTest, EveryLogIsHeadedByItsLabelAndPathInStartOrder) {
  const std::string out = Logs("", -1);
  const RunDir& dir = loaded_.run_dir;
  EXPECT_EQ(out, "==> supervisor (" + dir.SupervisorLog().string() +
                     ") <==\n"
                     "supervisor line\n"
                     "==> first (" +
                     dir.ServiceLog("first").string() +
                     ") <==\n"
                     "one\ntwo\nthree\n"
                     "==> second (" +
                     dir.ServiceLog("second").string() + ") <==\n")
      << "a service that has written nothing yet has an empty section";
}

TEST_F(StackLogsCommandTest, SupervisorAloneAndAllLinesWithANegativeCount) {
  EXPECT_EQ(Logs("supervisor", 50), "supervisor line\n");
  EXPECT_EQ(Logs("first", -1), "one\ntwo\nthree\n");
}

// Only this role's services: another role's service is refused with the names that would do.
TEST_F(StackLogsCommandTest, ARoleSeesOnlyItsOwnServices) {
  const std::string out = Logs("", -1, "control-pc");
  EXPECT_TRUE(Contains(out, "==> first")) << out;
  EXPECT_FALSE(Contains(out, "==> second")) << out;
  LogsOptions options;
  options.target = Target("control-pc");
  options.service = "second";
  try {
    RunLogs(env_, options);
    FAIL() << "another role's service";
  } catch (const StackError& error) {
    EXPECT_EQ(std::string(error.what()), "stack tiny has no service 'second' (supervisor, first)");
  }
}

}  // namespace
}  // namespace msact::stack::testing
