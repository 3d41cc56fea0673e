#pragma once

// The stack commands in process: a stacks directory with one small stack file whose services
// run /bin/sleep, and a StackEnvironment pointing at it. stdout is captured with gtest's
// CaptureStdout (the commands print with printf). Services can be left running as `up` would
// leave them (process group leader, pid file in the run directory) without a supervisor.

#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "services/stack/app.h"
#include "services/stack/loaded_stack.h"
#include "services/stack/process_control.h"
#include "tests/common/test_support.h"
#include "tests/stack/stack_test_support.h"

namespace msact::stack::testing {

class StackCommandsTest : public ::testing::Test {
 protected:
  StackCommandsTest() : dir_("msact_stack_commands") {
    std::filesystem::create_directories(dir_ / "stacks");
    WriteStack("tiny", R"(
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
)");
    env_.root = dir_.path().string();
    env_.bin_dir = (dir_.path() / "bin").string();
    env_.stacks_dir = (dir_.path() / "stacks").string();
    env_.path_dirs = {"/usr/bin", "/bin"};
    env_.environment = {{"HOME", dir_.path().string()}, {"TINY_SECONDS", "7"}};
    env_.host = "testhost";
    env_.cwd = dir_.path().string();
  }
  ~StackCommandsTest() override {
    for (const int pid : started_) kill(-pid, SIGKILL);
    if (processes_) {
      for (int i = 0; i < 500 && !started_.empty(); ++i) {
        for (const auto& [pid, status] : processes_->ReapExited()) Forget(pid);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
  }

  /// Writes stacks/<name>.toml.
  void WriteStack(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / ("stacks/" + name + ".toml")) << text;
  }
  StackTarget Target(const std::string& role = "", const std::string& stack = "tiny") const {
    return StackTarget{stack, role, dir_ / "run", ""};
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

  /// Starts service `name` of `stack` as `up` starts it (its own process group, its pid file
  /// in the run directory), but with no supervisor; returns its pid. The fixture kills what is
  /// left at the end.
  int StartService(const std::string& name, const std::string& stack = "tiny") {
    const LoadedStack loaded = Load(env_, Target("", stack));
    loaded.run_dir.CreateDirectories();
    if (!processes_) {
      run_dir_ = std::make_unique<RunDir>(loaded.run_dir);
      processes_ = std::make_unique<PosixProcessControl>(
          LaunchSettings{SearchDirs(env_), env_.cwd, env_.environment}, run_dir_.get(),
          &DefaultClock());
    }
    for (const ServiceSpec& service : loaded.spec.services) {
      if (service.name != name) continue;
      const int pid = processes_->Start(service);
      started_.push_back(pid);
      return pid;
    }
    ADD_FAILURE() << "stack " << stack << " has no service " << name;
    return -1;
  }
  /// How a process started by StartService ended: waits up to 10 s for it to be reaped.
  std::optional<ExitStatus> Reap(int pid) {
    for (int i = 0; i < 1000; ++i) {
      for (const auto& [exited, status] : processes_->ReapExited()) {
        Forget(exited);
        if (exited == pid) return status;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return std::nullopt;
  }

  msact::testing::ScopedTempDir dir_;
  StackEnvironment env_;

 private:
  void Forget(int pid) {
    started_.erase(std::remove(started_.begin(), started_.end(), pid), started_.end());
  }

  std::unique_ptr<RunDir> run_dir_;
  std::unique_ptr<PosixProcessControl> processes_;
  std::vector<int> started_;
};

}  // namespace msact::stack::testing
