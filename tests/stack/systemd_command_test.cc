// Tests services/stack/systemd_command.cc: `msact-stack systemd` (RunSystemd, declared in app.h).
#include "services/stack/app.h"

#include <filesystem>
#include <fstream>

#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

namespace fs = std::filesystem;

TEST_F(StackCommandsTest, SystemdWritesOneUnitPerStackWithTheVariablesItUsed) {
  SystemdOptions options;
  options.target = Target("control-pc");
  options.output_dir = dir_ / "units";
  int code = -1;
  const std::string out = Printed([&] { return RunSystemd(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Contains(out, "wrote ")) << out;
  EXPECT_TRUE(Contains(out, "sudo systemctl enable --now")) << out;
  int units = 0;
  std::string text;
  for (const auto& entry : fs::directory_iterator(dir_.path() / "units")) {
    ++units;
    text += ReadFile(entry.path());
  }
  EXPECT_GE(units, 1);
  EXPECT_TRUE(Contains(text, "TINY_SECONDS=7")) << text;
  EXPECT_TRUE(Contains(text, "--role control-pc")) << text;
}

// Without --output-dir the units are printed, nothing is written; the unit runs this
// msact-stack on the stack file with the run directory, and carries only the variables the
// stack file uses (and MSACT_ROOT), not the whole environment.
TEST_F(StackCommandsTest, SystemdPrintsTheUnitWhenNoDirectoryIsGiven) {
  SystemdOptions options;
  options.target = Target("gpu-host");
  int code = -1;
  const std::string out = Printed([&] { return RunSystemd(env_, options); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_EQ(out.rfind("# ---- msact-tiny-gpu-host.service ----\n", 0), 0u) << out;
  EXPECT_TRUE(Contains(out, "ExecStart=" + env_.bin_dir + "/msact-stack up " + env_.stacks_dir +
                                "/tiny.toml --run-dir " + (dir_ / "run") + " --role gpu-host\n"))
      << out;
  EXPECT_TRUE(Contains(out, "Environment=MSACT_ROOT=" + env_.root + "\n")) << out;
  EXPECT_FALSE(Contains(out, "HOME=")) << "a variable the stack file does not use: " << out;
  EXPECT_FALSE(Contains(out, "User=")) << out;
  EXPECT_FALSE(Contains(out, "msact-network.service")) << "no deploy/setup-network here";
  EXPECT_FALSE(fs::exists(dir_ / "units"));
}

// Where the tree has deploy/setup-network, a second unit runs it and the stack's unit needs it.
TEST_F(StackCommandsTest, SystemdAddsTheNetworkUnitWhereTheTreeHasSetupNetwork) {
  fs::create_directories(dir_ / "deploy");
  std::ofstream(dir_ / "deploy/setup-network") << "#!/bin/sh\n";
  SystemdOptions options;
  options.target = Target("control-pc");
  options.output_dir = dir_ / "units";
  const std::string out = Printed([&] { return RunSystemd(env_, options); });
  const std::string stack_unit = ReadFile(dir_ / "units/msact-tiny-control-pc.service");
  const std::string network_unit = ReadFile(dir_ / "units/msact-network.service");
  EXPECT_TRUE(Contains(stack_unit, "Requires=msact-network.service")) << stack_unit;
  EXPECT_TRUE(Contains(network_unit, "ExecStart=" + (dir_ / "deploy/setup-network")))
      << network_unit;
  EXPECT_TRUE(Contains(out, "sudo cp " + (dir_ / "units/msact-tiny-control-pc.service") + " " +
                                (dir_ / "units/msact-network.service") + " /etc/systemd/system/"))
      << out;
  EXPECT_TRUE(Contains(out, "enable --now msact-tiny-control-pc.service\n")) << out;
}

// With --user and no --run-dir the run directory is in that user's home, where the commands
// that user runs will look for it.
TEST_F(StackCommandsTest, SystemdForAUserKeepsTheRunDirectoryInThatUsersHome) {
  SystemdOptions options;
  options.target = Target("control-pc");
  options.target.run_dir.clear();
  options.user = "root";
  const std::string out = Printed([&] { return RunSystemd(env_, options); });
  EXPECT_TRUE(Contains(out, "User=root\n")) << out;
  EXPECT_TRUE(Contains(out, "--run-dir /root/.local/state/msact/tiny ")) << out;
  options.user = "msact-test-no-such-user";
  try {
    RunSystemd(env_, options);
    FAIL() << "a unit for a user who does not exist";
  } catch (const StackError& error) {
    EXPECT_TRUE(Contains(error.what(), "no user 'msact-test-no-such-user'")) << error.what();
  }
}

TEST_F(StackCommandsTest, SystemdRefusesARoleWithoutServicesAndAnUnrunnableService) {
  WriteStack("control",
             "[[service]]\nname = \"sim\"\nrole = \"control-pc\"\n"
             "command = \"sleep ${MSACT_TEST_UNSET_SECONDS}\"\n");
  SystemdOptions options;
  options.target = Target("gpu-host", "control");
  options.output_dir = dir_ / "units";
  EXPECT_THROW(RunSystemd(env_, options), StackError);
  options.target = Target("control-pc", "control");
  EXPECT_THROW(RunSystemd(env_, options), StackFileError);
  EXPECT_FALSE(fs::exists(dir_ / "units")) << "no unit for a stack that cannot run";
}

}  // namespace
}  // namespace msact::stack::testing
