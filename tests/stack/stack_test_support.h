#pragma once

// Helpers of the msact-stack process tests (stack_up_test, two_host_test, shipped_stacks_test).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "services/stack/run_dir.h"
#include "tests/common/test_support.h"
#include "tests/common/tiny_checkpoint.h"

namespace msact::stack::testing {

/// Runs `args` (args[0] a path) to its end with stdout and stderr in `output`; its exit code, or
/// -1 when it did not exit normally. `scratch` is a file for the output.
inline int RunCaptured(std::vector<std::string> args, const std::string& scratch,
                       std::string* output) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, scratch.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const int error = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (error != 0) return -1;
  const int status = msact::testing::WaitProcess(pid);
  std::ifstream in(scratch);
  std::stringstream text;
  text << in.rdbuf();
  *output = text.str();
  return status;
}

inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

/// Polls `condition` every 100 ms for up to `timeout_s`; whether it became true.
inline bool WaitUntil(const std::function<bool()>& condition, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  while (!condition()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return true;
}

/// True when process `pid` has ended (a zombie has: this machine's init may be slow to reap).
inline bool ProcessGone(int pid) { return !DescribeProcess(pid).has_value(); }
/// True when no process of group `pgid` runs.
inline bool GroupGone(int pgid) { return !ProcessGroupAlive(pgid); }

/// Runs `msact-stack down` on `run_dir` when it goes out of scope, so that a failed test leaves
/// no stack running (and no process holding the test's output open, which would stall ctest).
class StackCleanup {
 public:
  StackCleanup(std::string msact_stack, std::string stack, std::string run_dir, std::string scratch)
      : msact_stack_(std::move(msact_stack)),
        stack_(std::move(stack)),
        run_dir_(std::move(run_dir)),
        scratch_(std::move(scratch)) {}
  ~StackCleanup() {
    std::string output;
    RunCaptured({msact_stack_, "down", stack_, "--run-dir", run_dir_}, scratch_, &output);
  }
  StackCleanup(const StackCleanup&) = delete;
  StackCleanup& operator=(const StackCleanup&) = delete;

 private:
  std::string msact_stack_, stack_, run_dir_, scratch_;
};

/// Trains the tiny MSACT checkpoint in `dir` and points the shipped sim-eval stack's variables
/// at it (MSACT_CHECKPOINT, MSACT_IMAGE 48x64, one policy thread), so the stack file is used
/// unchanged. Returns the checkpoint.
inline std::filesystem::path FitSimEvalToTinyCheckpoint(const std::filesystem::path& dir,
                                                        const std::string& sim_binary,
                                                        const std::string& policy_binary) {
  const std::filesystem::path checkpoint =
      msact::testing::TinyCheckpoint(dir, "msact", sim_binary, policy_binary);
  EXPECT_TRUE(std::filesystem::exists(checkpoint / "config.json"));
  setenv("MSACT_CHECKPOINT", checkpoint.c_str(), 1);
  setenv("MSACT_IMAGE", "48x64", 1);
  setenv("MSACT_POLICY_THREADS", "1", 1);
  // Port 0: a free one, so tests beside a running stack do not fight over 8080.
  setenv("MSACT_VIEWER_LISTEN", "127.0.0.1:0", 1);
  return checkpoint;
}

}  // namespace msact::stack::testing
