#include "services/sim/evaluation.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace msact::sim {
namespace {

nlohmann::json EpisodeJson(const EpisodeOutcome& e) {
  return {{"seed", e.seed},
          {"max_reward_stage", e.max_stage},
          {"ticks", e.ticks},
          {"answered_ticks", e.answered_ticks},
          {"mean_response_ms", e.mean_response_ms}};
}

}  // namespace

EvalReport Summarize(TaskId task, const std::vector<EpisodeOutcome>& episodes) {
  EvalReport report;
  report.task = task;
  report.episodes = episodes;
  const int64_t n = static_cast<int64_t>(episodes.size());
  for (const StageColumn& column : PaperColumns(task)) {
    ColumnResult result{column.name, column.min_stage, 0, 0, {}};
    for (const auto& e : episodes) result.successes += e.max_stage >= column.min_stage ? 1 : 0;
    result.rate = n > 0 ? static_cast<double>(result.successes) / n : 0;
    result.interval_99 = WilsonInterval(result.successes, n);
    report.columns.push_back(result);
  }
  double response_sum = 0;
  int64_t answered = 0, ticks = 0;
  for (const auto& e : episodes) {
    response_sum += e.mean_response_ms * e.answered_ticks;
    answered += e.answered_ticks;
    ticks += e.ticks;
  }
  report.mean_response_ms = answered > 0 ? response_sum / answered : 0;
  report.answered_fraction = ticks > 0 ? static_cast<double>(answered) / ticks : 0;
  return report;
}

std::string FormatTable(const EvalReport& report) {
  std::string text;
  char line[160];
  std::snprintf(line, sizeof(line), "%s: %zu episodes\n", TaskName(report.task),
                report.episodes.size());
  text += line;
  std::snprintf(line, sizeof(line), "%-10s %9s %8s   %s\n", "stage", "successes", "rate",
                "99% Wilson interval");
  text += line;
  for (const ColumnResult& c : report.columns) {
    std::snprintf(line, sizeof(line), "%-10s %4ld/%-4zu %7.1f%%   [%5.1f%% - %5.1f%%]\n",
                  c.name.c_str(), static_cast<long>(c.successes), report.episodes.size(),
                  100 * c.rate, 100 * c.interval_99.lo, 100 * c.interval_99.hi);
    text += line;
  }
  std::snprintf(line, sizeof(line),
                "mean policy response: %.1f ms; ticks answered in time: %.1f%%\n",
                report.mean_response_ms, 100 * report.answered_fraction);
  text += line;
  return text;
}

std::string ToJson(const EvalReport& report) {
  nlohmann::json root;
  root["task"] = TaskName(report.task);
  root["episodes"] = report.episodes.size();
  root["mean_response_ms"] = report.mean_response_ms;
  root["answered_fraction"] = report.answered_fraction;
  for (const ColumnResult& c : report.columns) {
    root["stages"].push_back({{"name", c.name},
                              {"min_reward_stage", c.min_stage},
                              {"successes", c.successes},
                              {"rate", c.rate},
                              {"wilson_99", {c.interval_99.lo, c.interval_99.hi}}});
  }
  for (const EpisodeOutcome& e : report.episodes) {
    root["per_episode"].push_back(EpisodeJson(e));
  }
  return root.dump(2);
}

std::string EpisodeToJson(const EpisodeOutcome& episode) { return EpisodeJson(episode).dump(2); }

EpisodeOutcome EpisodeFromJson(const std::string& text) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    EpisodeOutcome e;
    e.seed = j.at("seed").get<uint64_t>();
    e.max_stage = j.at("max_reward_stage").get<int>();
    e.ticks = j.at("ticks").get<int64_t>();
    e.answered_ticks = j.at("answered_ticks").get<int64_t>();
    e.mean_response_ms = j.at("mean_response_ms").get<double>();
    return e;
  } catch (const nlohmann::json::exception& error) {
    throw std::runtime_error(std::string("episode result: ") + error.what());
  }
}

}  // namespace msact::sim
