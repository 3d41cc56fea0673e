#include "services/stack/loaded_stack.h"

#include <algorithm>
#include <filesystem>

namespace msact::stack {

namespace fs = std::filesystem;

std::optional<std::string> EnvValue(const StackEnvironment& env, const std::string& name) {
  const auto it = env.environment.find(name);
  if (it == env.environment.end()) return std::nullopt;
  return it->second;
}

std::vector<std::string> ShippedStacks(const StackEnvironment& env) {
  std::vector<std::string> names;
  std::error_code error;
  for (const auto& entry : fs::directory_iterator(env.stacks_dir, error)) {
    if (entry.path().extension() == ".toml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string ResolveStackPath(const StackEnvironment& env, const std::string& stack) {
  const bool is_path =
      stack.find('/') != std::string::npos || fs::path(stack).extension() == ".toml";
  const fs::path path = is_path ? fs::path(stack) : fs::path(env.stacks_dir) / (stack + ".toml");
  if (fs::exists(path)) return fs::absolute(path).lexically_normal().string();
  std::string known;
  for (const std::string& name : ShippedStacks(env)) known += " " + name;
  throw StackError("no stack '" + stack + "' (no file " + path.string() + "); stacks in " +
                   env.stacks_dir + ":" + (known.empty() ? " none" : known));
}

VariableLookup StackVariables(const StackEnvironment& env, const std::string& stack_name,
                              std::map<std::string, std::string>* used) {
  return [&env, stack_name, used](const std::string& name) -> std::optional<std::string> {
    if (name == "MSACT_ROOT") return env.root;
    if (name == "MSACT_BIN") return env.bin_dir;
    if (name == "MSACT_STACK") return stack_name;
    std::optional<std::string> value = EnvValue(env, name);
    if (value && used != nullptr) (*used)[name] = *value;
    return value;
  };
}

LoadedStack Load(const StackEnvironment& env, const StackTarget& target,
                 std::map<std::string, std::string>* used_variables) {
  const std::string path = ResolveStackPath(env, target.stack);
  const std::string name = fs::path(path).stem().string();
  StackSpec spec = LoadStackFile(path, StackVariables(env, name, used_variables));
  std::optional<HostRole> role;
  if (!target.role.empty()) role = ParseHostRole(target.role);
  std::vector<ServiceSpec> local = ServicesForRole(spec, role);
  const fs::path run_dir = !target.run_dir.empty()
                               ? fs::absolute(target.run_dir)
                               : DefaultRunDir(name, EnvValue(env, "XDG_STATE_HOME").value_or(""),
                                               EnvValue(env, "HOME").value_or(""));
  return LoadedStack{std::move(spec), std::move(local), role, RunDir(run_dir)};
}

std::vector<std::string> SearchDirs(const StackEnvironment& env) {
  std::vector<std::string> dirs = {env.bin_dir};
  dirs.insert(dirs.end(), env.path_dirs.begin(), env.path_dirs.end());
  return dirs;
}

std::string StackUrl(const LoadedStack& loaded, const StackTarget& target) {
  return ResolveLcmUrl(!target.lcm_url.empty() ? target.lcm_url : loaded.spec.lcm_url);
}

}  // namespace msact::stack
