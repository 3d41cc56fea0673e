// Every stack shipped in deploy/stacks runs what exists: each command names an executable of
// this build, every --flag it passes is one that executable (or its subcommand) documents in
// --help, and every file of the repository it names is there.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <map>

#include "services/stack/process_control.h"
#include "services/stack/stack_file.h"
#include "tests/stack/stack_test_support.h"

namespace msact::stack {
namespace {

namespace fs = std::filesystem;

// True when `help` lists `flag` as a whole word (not only a longer flag it starts).
bool Documents(const std::string& help, const std::string& flag) {
  for (size_t at = help.find(flag); at != std::string::npos; at = help.find(flag, at + 1)) {
    const size_t end = at + flag.size();
    if (end == help.size() || !(std::isalnum(static_cast<unsigned char>(help[end])) ||
                                help[end] == '-' || help[end] == '_')) {
      return true;
    }
  }
  return false;
}

TEST(ShippedStacksTest, ShippedCommandsNameBuiltExecutablesAndFlagsTheyTake) {
  const msact::testing::ScopedTempDir temp("msact_stack_files");
  const std::map<std::string, std::string> variables = {{"MSACT_ROOT", MSACT_SOURCE_DIR},
                                                        {"MSACT_CHECKPOINT", "runs/final"}};
  std::map<std::string, std::string> help;  // by executable + subcommand
  int commands = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(MSACT_SOURCE_DIR) / "deploy/stacks")) {
    const StackSpec stack = LoadStackFile(entry.path().string(), [&](const std::string& name) {
      const auto it = variables.find(name);
      return it == variables.end() ? std::nullopt : std::optional<std::string>(it->second);
    });
    for (const ServiceSpec& service : stack.services) {
      SCOPED_TRACE(stack.name + ": " + service.name);
      const std::optional<std::string> executable =
          FindExecutable(service.argv[0], {MSACT_BIN_DIR}, "/");
      ASSERT_TRUE(executable.has_value())
          << service.argv[0] << " is not built in " << MSACT_BIN_DIR;
      const std::string subcommand =
          service.argv.size() > 1 && service.argv[1][0] != '-' ? service.argv[1] : "";
      const std::string key = *executable + " " + subcommand;
      if (help.count(key) == 0) {
        std::string top, sub;
        EXPECT_EQ(testing::RunCaptured({*executable, "--help"}, temp / "help.txt", &top), 0);
        if (!subcommand.empty()) {
          EXPECT_EQ(
              testing::RunCaptured({*executable, subcommand, "--help"}, temp / "help.txt", &sub), 0)
              << subcommand << " is not a subcommand: " << sub;
        }
        help[key] = top + sub;
      }
      for (const std::string& word : service.argv) {
        if (word.rfind("--", 0) == 0) {
          const std::string flag = word.substr(0, word.find('='));
          EXPECT_TRUE(Documents(help[key], flag)) << flag << " is not a flag of " << key;
        }
        if (word.rfind(MSACT_SOURCE_DIR, 0) == 0) {
          EXPECT_TRUE(fs::exists(word)) << word << " does not exist";
        }
      }
      ++commands;
    }
  }
  EXPECT_EQ(commands, 19);
}

TEST(ShippedStacksTest, FlagMatchingIsByWholeWord) {
  EXPECT_TRUE(Documents("  --mode TEXT\n", "--mode"));
  EXPECT_TRUE(Documents("-n,--lines", "--lines"));
  EXPECT_FALSE(Documents("  --mode-x TEXT\n", "--mode"));
  EXPECT_FALSE(Documents("  --modes\n", "--mode"));
}

}  // namespace
}  // namespace msact::stack
