// msact-stack: starts, supervises, watches and stops a stack of msact services described by a
// TOML stack file (deploy/stacks/), on one host or split over a control PC and a GPU host.
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <filesystem>
#include <sstream>

#include "services/common/exit_codes.h"
#include "services/common/flag_vocabulary.h"
#include "services/common/logging.h"
#include "services/common/service_options.h"
#include "services/stack/app.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using namespace msact::stack;

StackEnvironment HostEnvironment(const std::string& stacks_dir) {
  StackEnvironment env;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    const std::string text(*entry);
    const size_t equals = text.find('=');
    if (equals != std::string::npos)
      env.environment[text.substr(0, equals)] = text.substr(equals + 1);
  }
  const auto root = env.environment.find("MSACT_ROOT");
  env.root = root != env.environment.end() ? root->second : MSACT_SOURCE_DIR;
  env.bin_dir = fs::read_symlink("/proc/self/exe").parent_path().string();
  env.stacks_dir = !stacks_dir.empty() ? stacks_dir : env.root + "/deploy/stacks";
  std::istringstream path(env.environment.count("PATH") ? env.environment["PATH"] : "");
  for (std::string dir; std::getline(path, dir, ':');) env.path_dirs.push_back(dir);
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  env.host = host;
  env.cwd = fs::current_path().string();
  return env;
}

// Which roles a command takes: up, logs and systemd act for this host's role ($MSACT_ROLE by
// default); status shows every role unless asked; down stops whatever this host runs.
enum class Roles { kThisHost, kOnRequest, kNone };

void AddTarget(CLI::App* cmd, StackTarget* target, Roles roles = Roles::kThisHost) {
  cmd->add_option("stack", target->stack, "stack name (deploy/stacks/NAME.toml) or file")
      ->required();
  if (roles != Roles::kNone) {
    CLI::Option* role =
        cmd->add_option("--role", target->role,
                        "this host's role: control-pc, gpu-host or any (default: the whole stack)");
    if (roles == Roles::kThisHost) role->envname("MSACT_ROLE");
  }
  cmd->add_option("--run-dir", target->run_dir,
                  "pid files and logs (default: ~/.local/state/msact/STACK)");
  cmd->add_option("--lcm-url", target->lcm_url,
                  "LCM URL (default: the stack's lcm_url, else $LCM_DEFAULT_URL)");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("msact-stack: start, watch and stop a stack of msact services");
  app.require_subcommand(1);
  std::string log_level = "info", stacks_dir;
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str();
  app.add_option("--stacks-dir", stacks_dir,
                 "where stack names are looked up "
                 "(default: $MSACT_ROOT/deploy/stacks)");

  UpOptions up;
  CLI::App* up_cmd = app.add_subcommand("up", "start this host's services, supervise them");
  AddTarget(up_cmd, &up.target);
  up_cmd->add_flag("--detach", up.detach, "return once started; a daemon supervises");
  up_cmd->add_flag("--dry-run", up.dry_run, "print what would start");
  msact::AddDurationOption(up_cmd, "--timeout", &up.heartbeat_timeout_s,
                           "report services without a heartbeat this long after their start "
                           "(0s: the stack's heartbeat_timeout_s)");
  DownOptions down;
  CLI::App* down_cmd = app.add_subcommand("down", "stop the stack: SIGTERM, then SIGKILL");
  AddTarget(down_cmd, &down.target, Roles::kNone);
  msact::AddDurationOption(down_cmd, "--timeout", &down.timeout_s,
                           "wait this long for the supervisor (0s: the stack's stop timeouts)");
  StatusOptions status;
  CLI::App* status_cmd = app.add_subcommand("status", "heartbeat state and counters, live");
  AddTarget(status_cmd, &status.target, Roles::kOnRequest);
  status_cmd->add_flag("--once", status.once, "print once; exit 1 unless every service is healthy");
  msact::AddDurationOption(status_cmd, "--wait", &status.wait_s,
                           "--once: listen this long for heartbeats");
  LogsOptions logs;
  CLI::App* logs_cmd = app.add_subcommand("logs", "print (or follow) the stack's log files");
  AddTarget(logs_cmd, &logs.target);
  logs_cmd->add_option("service", logs.service, "one service (or 'supervisor'); default: all");
  logs_cmd->add_option("-n,--lines", logs.lines, "last lines of each log (< 0: all)")
      ->capture_default_str();
  logs_cmd->add_flag("-f,--follow", logs.follow, "keep printing what is appended");
  SystemdOptions systemd;
  CLI::App* systemd_cmd = app.add_subcommand("systemd", "write systemd units for the stack");
  AddTarget(systemd_cmd, &systemd.target);
  systemd_cmd->add_option("--output-dir", systemd.output_dir,
                          "write the units here (default: print)");
  systemd_cmd->add_option("--user", systemd.user, "run the stack as this user (default: root)");
  NetCheckOptions net;
  CLI::App* net_cmd =
      app.add_subcommand("net-check", "check that multicast reaches the other host and back");
  net_cmd->add_option("--lcm-url", net.lcm_url, "default: $LCM_DEFAULT_URL, else ttl=1");
  net_cmd->add_flag("--listen", net.listen, "answer the other host's probes");
  msact::AddDurationOption(
      net_cmd, "--timeout", &net.timeout_s,
      "wait this long for an answer (--listen: run this long; 0s: until Ctrl-C)");
  net_cmd->add_option("--probes", net.probes, "probes per size")->capture_default_str();
  app.add_subcommand("list", "the stacks in the stacks directory");
  if (const auto status = msact::ParseFlags(&app, argc, argv)) return *status;

  return msact::RunMain("msact-stack", [&] {
    msact::SetupLogging("msact-stack", log_level);
    const StackEnvironment env = HostEnvironment(stacks_dir);
    if (*up_cmd) return RunUp(env, up);
    if (*down_cmd) return RunDown(env, down);
    if (*status_cmd) return RunStatus(env, status);
    if (*logs_cmd) return RunLogs(env, logs);
    if (*systemd_cmd) return RunSystemd(env, systemd);
    if (*net_cmd) return RunNetCheck(env, net);
    return RunList(env);
  });
}
