// msact-experiment: reproduces the paper's simulated experiments from one protocol file
// (config/experiments/*.toml): scripted demonstrations, training of every variant, evaluation
// over LCM with the real msact-policy serve and msact-sim eval, and the report.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>

#include "services/common/exit_codes.h"
#include "services/common/logging.h"
#include "services/common/service_options.h"
#include "services/common/shutdown.h"
#include "services/experiment/experiment_runner.h"
#include "services/experiment/report.h"
#include "services/experiment/stage_plan.h"

namespace msact::experiment {
namespace {

std::string ShellLine(const std::vector<std::string>& argv) {
  std::string line;
  for (const std::string& arg : argv) {
    const bool plain = arg.find_first_of(" \t\"'$&;|<>()?*") == std::string::npos && !arg.empty();
    line += (line.empty() ? "" : " ") + (plain ? arg : "'" + arg + "'");
  }
  return line;
}

int PrintStatus(const Protocol& protocol) {
  std::printf("experiment %s (hash %.16s) in %s\n", protocol.name.c_str(), protocol.hash.c_str(),
              protocol.output_dir.c_str());
  for (const StageStatus& s : ReadStatus(protocol)) {
    std::printf("  %-9s %-45s %7lld/%-7lld %s\n", StageStateName(s.state), s.stage.id.c_str(),
                static_cast<long long>(s.done), static_cast<long long>(s.total), s.build.c_str());
  }
  return 0;
}

int PrintPlan(const Protocol& protocol, const CommandContext& context) {
  for (const Stage& stage : PlanStages(protocol)) {
    std::printf("# %s -> %s\n", stage.id.c_str(), stage.dir.c_str());
    if (stage.kind == StageKind::kEvaluation) {
      std::printf("%s &\n", ShellLine(ServeCommand(protocol, stage, context)).c_str());
    }
    std::printf("%s\n", ShellLine(StageCommand(protocol, stage, context)).c_str());
  }
  return 0;
}

}  // namespace
}  // namespace msact::experiment

int main(int argc, char** argv) {
  using namespace msact::experiment;
  std::string protocol_path;
  std::string bin_dir = std::filesystem::canonical("/proc/self/exe").parent_path().string();
  std::string log_level = "info";
  CLI::App app("msact-experiment: the paper's simulated experiments from one protocol file");
  app.require_subcommand(1);
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error");
  auto with_protocol = [&](CLI::App* cmd) {
    cmd->add_option("protocol", protocol_path, "protocol file (config/experiments/*.toml)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_option("--bin-dir", bin_dir, "where msact-sim and msact-policy are")
        ->capture_default_str();
  };
  std::string resnet18_weights;
  auto with_weights = [&](CLI::App* cmd) {
    cmd->add_option("--resnet18-weights", resnet18_weights,
                    "torchvision resnet18-*.pth (ImageNet): every variant's backbone starts from "
                    "it instead of random weights (no such file ships with Debian)")
        ->check(CLI::ExistingFile);
  };
  CLI::App* run = app.add_subcommand(
      "run", "run every stage not complete yet, resuming the started ones, then the report");
  with_protocol(run);
  with_weights(run);
  CLI::App* status = app.add_subcommand("status", "print each stage's state");
  with_protocol(status);
  with_weights(status);
  CLI::App* report = app.add_subcommand("report", "write report.md, results.json and plots now");
  with_protocol(report);
  with_weights(report);
  CLI::App* plan = app.add_subcommand("plan", "print every stage's commands, run nothing");
  with_protocol(plan);
  with_weights(plan);
  std::string adopt_id;
  bool adopt_complete = false;
  CLI::App* adopt = app.add_subcommand(
      "adopt",
      "declare that a stage's directory was made by its command outside the runner (e.g. "
      "demonstrations recorded by hand with the protocol's settings)");
  with_protocol(adopt);
  adopt->add_option("stage", adopt_id, "stage id as `status` prints it, e.g. 'demos insertion'")
      ->required();
  adopt->add_flag("--complete", adopt_complete, "its outputs are complete: never run it again");
  if (const auto status = msact::ParseFlags(&app, argc, argv)) return *status;

  return msact::RunMain("msact-experiment", [&] {
    msact::SetupLogging("msact-experiment", log_level);
    Protocol protocol = LoadProtocol(protocol_path);
    if (!resnet18_weights.empty()) UsePretrainedBackbone(&protocol, resnet18_weights);
    const CommandContext context{bin_dir, protocol.lcm_url};
    if (*status) return PrintStatus(protocol);
    if (*plan) return PrintPlan(protocol, context);
    if (*adopt) {
      AdoptStage(protocol, adopt_id, adopt_complete);
      return PrintStatus(protocol);
    }
    if (*report) {
      WriteReport(protocol);
      std::printf("%s/report.md\n", protocol.output_dir.c_str());
      return 0;
    }
    msact::InstallShutdownHandlers();
    ExperimentRunner runner(protocol, context);
    const bool finished = runner.Run([] { return msact::ShutdownRequested(); });
    WriteReport(protocol);
    std::printf("%s/report.md\n", protocol.output_dir.c_str());
    return static_cast<int>(finished ? msact::kExitOk : msact::kExitStopped);
  });
}
