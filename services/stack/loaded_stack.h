#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "services/common/lcm_node.h"
#include "services/stack/app.h"
#include "services/stack/run_dir.h"
#include "services/stack/stack_file.h"
#include "services/stack/variables.h"

namespace msact::stack {

/// [ms] how often the commands that wait (up, down, status) look again.
constexpr int kPollMs = 100;

/// A stack file read for one command, with what follows from it on this host.
struct LoadedStack {
  StackSpec spec;
  std::vector<ServiceSpec> local;  ///< the services this host's role runs
  std::optional<HostRole> role;
  RunDir run_dir;
};

/// The variable `name` of the caller's environment.
std::optional<std::string> EnvValue(const StackEnvironment& env, const std::string& name);
/// The stack names in env.stacks_dir (file stems), sorted.
std::vector<std::string> ShippedStacks(const StackEnvironment& env);
/// The stack file a STACK argument means: a path as given, else <stacks_dir>/<name>.toml.
/// @throws StackError naming the shipped stacks when there is no such file.
std::string ResolveStackPath(const StackEnvironment& env, const std::string& stack);
/// ${...} in stack files: MSACT_ROOT, MSACT_BIN and MSACT_STACK, then the environment; every
/// name found in the environment is added to `used` when it is given.
VariableLookup StackVariables(const StackEnvironment& env, const std::string& stack_name,
                              std::map<std::string, std::string>* used = nullptr);
/// Reads the target's stack file and selects this host's services and run directory.
/// @throws StackError, StackFileError.
LoadedStack Load(const StackEnvironment& env, const StackTarget& target,
                 std::map<std::string, std::string>* used_variables = nullptr);
/// Where bare commands are looked for: bin_dir, then $PATH.
std::vector<std::string> SearchDirs(const StackEnvironment& env);
/// The LCM URL a command uses: --lcm-url, else the stack file's, else the default.
std::string StackUrl(const LoadedStack& loaded, const StackTarget& target);

}  // namespace msact::stack
