#include "services/stack/app.h"

#include <pwd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "services/stack/loaded_stack.h"
#include "services/stack/systemd_units.h"

namespace msact::stack {

namespace fs = std::filesystem;

int RunSystemd(const StackEnvironment& env, const SystemdOptions& options) {
  std::map<std::string, std::string> used;
  const LoadedStack loaded = Load(env, options.target, &used);
  if (loaded.local.empty()) {
    throw StackError("stack " + loaded.spec.name + " has no services for role " +
                     options.target.role);
  }
  CheckRunnable(loaded.local);
  SystemdUnitSettings settings;
  settings.msact_stack = (fs::path(env.bin_dir) / "msact-stack").string();
  settings.stack_file = loaded.spec.source;
  settings.role = options.target.role;
  settings.run_dir = loaded.run_dir.root().string();
  if (!options.user.empty() && options.target.run_dir.empty()) {
    // The unit's user keeps the run directory in its own home, where its commands look.
    const passwd* user = getpwnam(options.user.c_str());
    if (user == nullptr) throw StackError("no user '" + options.user + "' on this host");
    settings.run_dir = DefaultRunDir(loaded.spec.name, "", user->pw_dir).string();
  }
  settings.working_dir = env.cwd;
  settings.lcm_url = options.target.lcm_url;
  settings.user = options.user;
  const fs::path setup_network = fs::path(env.root) / "deploy" / "setup-network";
  if (fs::exists(setup_network)) settings.setup_network = setup_network.string();
  settings.environment = used;
  settings.environment["MSACT_ROOT"] = env.root;
  const std::vector<UnitFile> units = MakeSystemdUnits(loaded.spec, loaded.local, settings);
  if (options.output_dir.empty()) {
    for (const UnitFile& unit : units) {
      std::printf("# ---- %s ----\n%s\n", unit.name.c_str(), unit.text.c_str());
    }
    return 0;
  }
  fs::create_directories(options.output_dir);
  std::string names;
  for (const UnitFile& unit : units) {
    const fs::path path = fs::path(options.output_dir) / unit.name;
    std::ofstream out(path, std::ios::trunc);
    out << unit.text;
    if (!out) throw StackError("cannot write " + path.string());
    std::printf("wrote %s\n", path.c_str());
    names += " " + unit.name;
  }
  std::printf(
      "install: sudo cp%s /etc/systemd/system/ && sudo systemctl daemon-reload && "
      "sudo systemctl enable --now %s\n",
      [&] {
        std::string paths;
        for (const UnitFile& unit : units) {
          paths += " " + (fs::path(options.output_dir) / unit.name).string();
        }
        return paths;
      }()
          .c_str(),
      units.front().name.c_str());
  return 0;
}

}  // namespace msact::stack
