#pragma once

// The stack commands in process: a stacks directory with one small stack file whose services
// run /bin/sleep, and a StackEnvironment pointing at it. stdout is captured with gtest's
// CaptureStdout (the commands print with printf).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "services/stack/app.h"
#include "tests/common/test_support.h"

namespace msact::stack::testing {

class StackCommandsTest : public ::testing::Test {
 protected:
  StackCommandsTest() : dir_("msact_stack_commands") {
    std::filesystem::create_directories(dir_ / "stacks");
    std::ofstream(dir_ / "stacks/tiny.toml") << R"(
[stack]
description = "two sleepers"
lcm_url = "memq://"

[[service]]
name = "first"
role = "control-pc"
command = "sleep ${TINY_SECONDS:-30}"

[[service]]
name = "second"
role = "gpu-host"
command = "sleep 30"
)";
    env_.root = dir_.path().string();
    env_.bin_dir = (dir_.path() / "bin").string();
    env_.stacks_dir = (dir_.path() / "stacks").string();
    env_.path_dirs = {"/usr/bin", "/bin"};
    env_.environment = {{"HOME", dir_.path().string()}, {"TINY_SECONDS", "7"}};
    env_.host = "testhost";
    env_.cwd = dir_.path().string();
  }

  StackTarget Target(const std::string& role = "") const {
    return StackTarget{"tiny", role, dir_ / "run", ""};
  }
  // Runs `command` with stdout captured; returns what it printed.
  template <typename Command>
  std::string Printed(Command command, int* result = nullptr) {
    ::testing::internal::CaptureStdout();
    const int code = command();
    std::fflush(stdout);
    const std::string out = ::testing::internal::GetCapturedStdout();
    if (result != nullptr) *result = code;
    return out;
  }

  msact::testing::ScopedTempDir dir_;
  StackEnvironment env_;
};

}  // namespace msact::stack::testing
