// Tests services/stack/list_command.cc: `msact-stack list` (RunList, declared in app.h).
#include "services/stack/app.h"

#include <fstream>

#include "tests/stack/stack_commands_fixture.h"

namespace msact::stack::testing {
namespace {

TEST_F(StackCommandsTest, ListShowsEachStackWithItsServicesAndAnUnusableOne) {
  std::ofstream(dir_ / "stacks/broken.toml") << "[stack\n";
  int code = -1;
  const std::string out = Printed([&] { return RunList(env_); }, &code);
  EXPECT_EQ(code, 0);
  EXPECT_TRUE(Contains(out, "tiny: two sleepers")) << out;
  EXPECT_TRUE(Contains(out, "first")) << out;
  EXPECT_TRUE(Contains(out, "sleep 7")) << out;
  EXPECT_TRUE(Contains(out, "broken: cannot be used")) << out;
}

TEST_F(StackCommandsTest, ListPrintsTheStacksInNameOrderWithRoleAndCommandPerService) {
  WriteStack("alpha",
             "[stack]\ndescription = \"first by name\"\n"
             "[[service]]\nname = \"only\"\ncommand = \"sleep 1\"\n");
  std::ofstream(dir_ / "stacks/notes.txt") << "not a stack file";
  const std::string out = Printed([&] { return RunList(env_); });
  EXPECT_EQ(out,
            "alpha: first by name\n"
            "  only       any        sleep 1\n"
            "tiny: two sleepers\n"
            "  first      control-pc sleep 7\n"
            "  second     gpu-host   sleep 30\n");
}

// A service whose variable is unset here is listed, saying why it cannot run, and does not
// make the whole stack unusable (another host may set it).
TEST_F(StackCommandsTest, ListNamesTheUnsetVariableOfAServiceThatCannotRunHere) {
  WriteStack("gpu",
             "[[service]]\nname = \"policy\"\nrole = \"gpu-host\"\n"
             "command = \"msact-policy serve --checkpoint ${MSACT_TEST_UNSET_CKPT}\"\n");
  const std::string out = Printed([&] { return RunList(env_); });
  EXPECT_TRUE(Contains(out, "gpu: \n")) << out;
  EXPECT_TRUE(Contains(out, "(cannot run here: ")) << out;
  EXPECT_TRUE(Contains(out, "MSACT_TEST_UNSET_CKPT")) << out;
  EXPECT_FALSE(Contains(out, "gpu: cannot be used")) << out;
}

TEST_F(StackCommandsTest, ListOfAnEmptyOrMissingStacksDirectoryPrintsNothing) {
  env_.stacks_dir = (dir_.path() / "no-such-dir").string();
  int code = -1;
  EXPECT_EQ(Printed([&] { return RunList(env_); }, &code), "");
  EXPECT_EQ(code, 0);
}

}  // namespace
}  // namespace msact::stack::testing
