#include "services/experiment/stage_plan.h"

#include <cstdio>
#include <filesystem>
#include <utility>

namespace msact::experiment {
namespace {

namespace fs = std::filesystem;

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.15g", value);
  return text;
}

std::string Join(const std::vector<std::string>& parts) {
  std::string joined;
  for (const auto& part : parts) joined += (joined.empty() ? "" : ",") + part;
  return joined;
}

std::string Bin(const CommandContext& context, const std::string& name) {
  return (fs::path(context.bin_dir) / name).string();
}

// argv of `program subcommand` followed by `flags`, each a flag and its value.
using FlagValues = std::vector<std::pair<std::string, std::string>>;
std::vector<std::string> Argv(std::string program, std::string subcommand,
                              const FlagValues& flags) {
  std::vector<std::string> argv = {std::move(program), std::move(subcommand)};
  for (const auto& [flag, value] : flags) argv.insert(argv.end(), {flag, value});
  return argv;
}

}  // namespace

const char* StageKindName(StageKind kind) {
  switch (kind) {
    case StageKind::kDemonstrations:
      return "demonstrations";
    case StageKind::kTraining:
      return "training";
    case StageKind::kEvaluation:
      return "evaluation";
  }
  return "?";
}

std::vector<Stage> PlanStages(const Protocol& p) {
  const fs::path out(p.output_dir);
  std::vector<Stage> stages;
  for (const std::string& task : p.tasks) {
    Stage demos;
    demos.kind = StageKind::kDemonstrations;
    demos.id = "demos " + task;
    demos.task = task;
    demos.episodes = p.demonstrations.episodes;
    demos.dir = (out / "demos" / task).string();
    demos.identity_hash = Sha256Hex(DemonstrationsIdentity(p, task));
    stages.push_back(demos);

    auto evaluation = [&](const VariantSpec& v, const std::string& condition, int episodes,
                          int64_t step) {
      Stage e;
      e.kind = StageKind::kEvaluation;
      e.task = task;
      e.variant = v.name;
      e.condition = condition;
      e.checkpoint_step = step;
      e.episodes = episodes;
      const std::string leaf = step < 0 ? condition : CheckpointDirName(step);
      e.id = "eval " + task + "/" + v.name + "/" + leaf;
      e.dir = (out / "eval" / task / v.name / leaf).string();
      e.input_dir = (out / "train" / task / v.name).string();
      e.identity_hash = Sha256Hex(EvaluationIdentity(p, task, v, condition, episodes, step));
      return e;
    };
    for (const VariantSpec& v : p.variants) {
      Stage train;
      train.kind = StageKind::kTraining;
      train.id = "train " + task + "/" + v.name;
      train.task = task;
      train.variant = v.name;
      train.steps = v.training.steps;
      train.dir = (out / "train" / task / v.name).string();
      train.input_dir = demos.dir;
      train.identity_hash = Sha256Hex(TrainingIdentity(p, task, v));
      stages.push_back(train);
      stages.push_back(evaluation(v, "clean", p.evaluation.episodes, -1));
      if (p.evaluation.analysis_episodes > 0) {
        stages.push_back(evaluation(v, "analysis", p.evaluation.analysis_episodes, -1));
      }
    }
    for (const VariantSpec& v : p.variants) {
      for (const std::string& condition : v.conditions) {
        stages.push_back(evaluation(v, condition, p.evaluation.conditions.at(condition), -1));
      }
    }
    for (const VariantSpec& v : p.variants) {
      for (int64_t step : p.evaluation.series_steps) {
        if (step >= v.training.steps) continue;  // the final model is evaluated anyway
        stages.push_back(evaluation(v, "clean", p.evaluation.series_episodes, step));
      }
    }
  }
  return stages;
}

std::string EvaluatedCheckpoint(const Stage& stage) {
  const fs::path run(stage.input_dir);
  return (stage.checkpoint_step < 0
              ? run / "final"
              : run / "checkpoints" / CheckpointDirName(stage.checkpoint_step))
      .string();
}

std::vector<std::string> StageCommand(const Protocol& p, const Stage& stage,
                                      const CommandContext& context,
                                      const std::string& resume_checkpoint) {
  const DemonstrationSettings& d = p.demonstrations;
  switch (stage.kind) {
    case StageKind::kDemonstrations:
      return Argv(Bin(context, "msact-sim"), "record-scripted",
                  {{"--task", stage.task},
                   {"--cameras", Join(d.cameras)},
                   {"--image", d.image},
                   {"--seed", std::to_string(d.seed)},
                   {"--episodes", std::to_string(d.episodes)},
                   {"--episode-ticks", std::to_string(d.episode_ticks)},
                   {"--out", stage.dir}});
    case StageKind::kTraining: {
      const VariantSpec& v = FindVariant(p, stage.variant);
      const TrainingSettings& s = v.training;
      FlagValues flags = {{"--episodes", stage.input_dir},
                          {"--output", stage.dir},
                          {"--variant", v.model},
                          {"--cameras", Join(d.cameras)},
                          {"--image", d.image},
                          {"--steps", std::to_string(s.steps)},
                          {"--batch", std::to_string(s.batch)},
                          {"--lr", Number(s.lr)},
                          {"--backbone-lr", Number(s.backbone_lr)},
                          {"--attention-lr", Number(s.attention_lr)},
                          {"--weight-decay", Number(s.weight_decay)},
                          {"--kl-weight", Number(s.kl_weight)},
                          {"--attention-loss-weight", Number(s.attention_loss_weight)},
                          {"--seed", std::to_string(s.seed)},
                          {"--device", s.device},
                          {"--threads", std::to_string(s.threads)},
                          {"--precision", s.precision},
                          {"--checkpoint-interval", std::to_string(s.checkpoint_interval)},
                          {"--validation-interval", std::to_string(s.validation_interval)}};
      if (!s.model_config.empty()) flags.emplace_back("--model-config", s.model_config);
      if (!s.resnet18_weights.empty()) flags.emplace_back("--resnet18-weights", s.resnet18_weights);
      if (!resume_checkpoint.empty()) flags.emplace_back("--resume", resume_checkpoint);
      return Argv(Bin(context, "msact-policy"), "train", flags);
    }
    case StageKind::kEvaluation: {
      const EvaluationSettings& e = p.evaluation;
      FlagValues flags = {{"--lcm-url", context.lcm_url},
                          {"--task", stage.task},
                          {"--cameras", Join(d.cameras)},
                          {"--image", d.image},
                          {"--mode", e.mode},
                          {"--seed", std::to_string(e.seed)},
                          {"--episodes", std::to_string(stage.episodes)},
                          {"--episode-ticks", std::to_string(e.episode_ticks)},
                          {"--results-dir", (fs::path(stage.dir) / "episodes").string()},
                          {"--json", (fs::path(stage.dir) / "summary.json").string()}};
      if (stage.condition == "analysis") {
        flags.emplace_back("--trace-dir", (fs::path(stage.dir) / "traces").string());
      } else if (stage.condition != "clean") {
        flags.emplace_back("--disturbance", stage.condition);
      }
      return Argv(Bin(context, "msact-sim"), "eval", flags);
    }
  }
  return {};
}

std::vector<std::string> ServeCommand(const Protocol& p, const Stage& stage,
                                      const CommandContext& context) {
  const EvaluationSettings& e = p.evaluation;
  return Argv(Bin(context, "msact-policy"), "serve",
              {{"--lcm-url", context.lcm_url},
               {"--checkpoint", EvaluatedCheckpoint(stage)},
               {"--device", e.device},
               {"--threads", std::to_string(e.threads)},
               {"--precision", e.precision},
               {"--log-level", "warn"}});
}

}  // namespace msact::experiment
