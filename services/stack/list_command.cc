#include "services/stack/app.h"

#include <cstdio>
#include <filesystem>

#include "services/stack/command_line.h"
#include "services/stack/loaded_stack.h"

namespace msact::stack {

int RunList(const StackEnvironment& env) {
  for (const std::string& name : ShippedStacks(env)) {
    try {
      const LoadedStack loaded = Load(env, StackTarget{name, "", "", ""});
      std::printf("%s: %s\n", name.c_str(), loaded.spec.description.c_str());
      for (const ServiceSpec& s : loaded.spec.services) {
        std::printf("  %-10s %-10s %s\n", s.name.c_str(), HostRoleName(s.role),
                    s.unresolved.empty() ? JoinCommandLine(s.argv).c_str()
                                         : ("(cannot run here: " + s.unresolved + ")").c_str());
      }
    } catch (const std::exception& error) {
      std::printf("%s: cannot be used: %s\n", name.c_str(), error.what());
    }
  }
  return 0;
}

}  // namespace msact::stack
