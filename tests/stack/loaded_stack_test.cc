#include "services/stack/loaded_stack.h"

#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

using LoadedStackTest = StackCommandsTest;

TEST_F(LoadedStackTest, ANameIsAFileInTheStacksDirectoryAndAPathIsItself) {
  EXPECT_EQ(ResolveStackPath(env_, "tiny"), dir_ / "stacks/tiny.toml");
  EXPECT_EQ(ResolveStackPath(env_, dir_ / "stacks/tiny.toml"), dir_ / "stacks/tiny.toml");
  EXPECT_EQ(ShippedStacks(env_), std::vector<std::string>{"tiny"});
}

TEST_F(LoadedStackTest, AnUnknownStackNamesTheOnesThereAre) {
  try {
    ResolveStackPath(env_, "tinny");
    FAIL() << "no error";
  } catch (const StackError& error) {
    EXPECT_NE(std::string(error.what()).find("no stack 'tinny'"), std::string::npos);
    EXPECT_NE(std::string(error.what()).find(": tiny"), std::string::npos) << error.what();
  }
}

TEST_F(LoadedStackTest, LoadSelectsTheRolesServicesVariablesAndRunDirectory) {
  std::map<std::string, std::string> used;
  const LoadedStack all = Load(env_, StackTarget{"tiny", "", "", ""}, &used);
  EXPECT_EQ(all.local.size(), 2u);
  EXPECT_FALSE(all.role);
  EXPECT_EQ(all.local[0].argv, (std::vector<std::string>{"sleep", "7"}));
  EXPECT_EQ(used.at("TINY_SECONDS"), "7");
  // No run directory given: under $HOME, named after the stack.
  EXPECT_NE(all.run_dir.root().string().find(dir_.path().string()), std::string::npos);
  EXPECT_NE(all.run_dir.root().string().find("tiny"), std::string::npos);

  const LoadedStack gpu = Load(env_, Target("gpu-host"));
  ASSERT_EQ(gpu.local.size(), 1u);
  EXPECT_EQ(gpu.local[0].name, "second");
  EXPECT_EQ(gpu.run_dir.root(), dir_.path() / "run");
  EXPECT_EQ(StackUrl(gpu, Target()), "memq://");
  StackTarget other = Target();
  other.lcm_url = "udpm://239.255.76.67:7700?ttl=0";
  EXPECT_EQ(StackUrl(gpu, other), other.lcm_url);
  EXPECT_EQ(SearchDirs(env_).front(), env_.bin_dir);
}

}  // namespace
}  // namespace msact::stack::testing
