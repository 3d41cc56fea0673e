// The msact-stack subcommands in process (list, up --dry-run, down, logs, status --once,
// systemd); stack_up_test runs `up` for real, with processes and heartbeats.
#include <filesystem>
#include <fstream>

#include "services/stack/loaded_stack.h"
#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

bool Has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST_F(StackCommandsTest, ListShowsEachStackWithItsServicesAndAnUnusableOne) {
  std::ofstream(dir_ / "stacks/broken.toml") << "[stack\n";
  int code = -1;
  const std::string out = Printed([&] { return RunList(env_); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Has(out, "tiny: two sleepers")) << out;
  EXPECT_TRUE(Has(out, "first")) << out;
  EXPECT_TRUE(Has(out, "sleep 7")) << out;
  EXPECT_TRUE(Has(out, "broken: cannot be used")) << out;
}

TEST_F(StackCommandsTest, UpDryRunPrintsTheCommandsAndStartsNothing) {
  UpOptions options;
  options.target = Target("control-pc");
  options.dry_run = true;
  int code = -1;
  const std::string out = Printed([&] { return RunUp(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Has(out, "stack tiny on memq://")) << out;
  EXPECT_TRUE(Has(out, "first [control-pc")) << out;
  EXPECT_FALSE(Has(out, "second")) << "another role's service";
  EXPECT_FALSE(std::filesystem::exists(dir_ / "run")) << "a dry run creates nothing";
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
    EXPECT_TRUE(Has(error.what(), "'msact-nonexistent' not found")) << error.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ / "run/supervisor.pid"));
}

TEST_F(StackCommandsTest, DownWithNothingRunningSaysSo) {
  DownOptions options;
  options.target = Target();
  int code = -1;
  const std::string out = Printed([&] { return RunDown(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Has(out, "tiny is not up on this host")) << out;
}

TEST_F(StackCommandsTest, LogsPrintsTheLastLinesOfEachLogAndRefusesAnUnknownService) {
  const LoadedStack loaded = Load(env_, Target());
  loaded.run_dir.CreateDirectories();
  std::ofstream(loaded.run_dir.ServiceLog("first")) << "one\ntwo\nthree\n";
  std::ofstream(loaded.run_dir.SupervisorLog()) << "supervisor line\n";
  LogsOptions options;
  options.target = Target();
  options.service = "first";
  options.lines = 2;
  std::string out = Printed([&] { return RunLogs(env_, options); });
  EXPECT_EQ(out, "two\nthree\n");
  options.service.clear();
  out = Printed([&] { return RunLogs(env_, options); });
  EXPECT_TRUE(Has(out, "==> supervisor")) << out;
  EXPECT_TRUE(Has(out, "supervisor line")) << out;
  EXPECT_TRUE(Has(out, "==> first")) << out;
  options.service = "third";
  EXPECT_THROW(RunLogs(env_, options), StackError);
}

TEST_F(StackCommandsTest, StatusOnceReportsSilentServicesAsUnhealthy) {
  StatusOptions options;
  options.target = Target();
  options.once = true;
  options.wait_s = 0.2;
  int code = -1;
  const std::string out = Printed([&] { return RunStatus(env_, options); }, &code);
  EXPECT_EQ(code, 1) << "no service heartbeats";
  EXPECT_TRUE(Has(out, "stack tiny on memq://")) << out;
  EXPECT_TRUE(Has(out, "supervisor on testhost: not running")) << out;
  EXPECT_TRUE(Has(out, "first")) << out;
  EXPECT_TRUE(Has(out, "second")) << out;
}

TEST_F(StackCommandsTest, SystemdWritesOneUnitPerStackWithTheVariablesItUsed) {
  SystemdOptions options;
  options.target = Target("control-pc");
  options.output_dir = dir_ / "units";
  int code = -1;
  const std::string out = Printed([&] { return RunSystemd(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Has(out, "wrote ")) << out;
  EXPECT_TRUE(Has(out, "sudo systemctl enable --now")) << out;
  int units = 0;
  std::string text;
  for (const auto& entry : std::filesystem::directory_iterator(dir_.path() / "units")) {
    ++units;
    std::ifstream in(entry.path());
    text += std::string(std::istreambuf_iterator<char>(in), {});
  }
  EXPECT_GE(units, 1);
  EXPECT_TRUE(Has(text, "TINY_SECONDS=7")) << text;
  EXPECT_TRUE(Has(text, "--role control-pc")) << text;
}

}  // namespace
}  // namespace msact::stack::testing
