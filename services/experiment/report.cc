#include "services/experiment/report.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "services/common/line_plot.h"
#include "services/common/metrics_csv.h"
#include "services/common/progress.h"
#include "services/common/statistics.h"
#include "services/experiment/attention_analysis.h"
#include "services/experiment/experiment_runner.h"
#include "services/experiment/stage_plan.h"

namespace msact::experiment {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Format(const char* format, double a, double b = 0, double c = 0) {
  char text[96];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

/// One evaluation's figures from its summary.json.
struct EvalFigures {
  bool complete = false;  // the stage is; its summary.json may still be absent (adopted)
  bool present = false;
  int64_t episodes = 0;
  std::vector<std::string> stage_names;
  std::vector<int64_t> successes;
  double mean_response_ms = 0;
};

EvalFigures ReadEval(const Stage& stage, bool complete) {
  EvalFigures f;
  f.complete = complete;
  const fs::path path = fs::path(stage.dir) / "summary.json";
  if (!complete || !fs::exists(path)) return f;
  std::ifstream in(path);
  const json j = json::parse(in);
  f.present = true;
  f.episodes = j.at("episodes").get<int64_t>();
  f.mean_response_ms = j.value("mean_response_ms", 0.0);
  for (const json& s : j.at("stages")) {
    f.stage_names.push_back(s.at("name").get<std::string>());
    f.successes.push_back(s.at("successes").get<int64_t>());
  }
  return f;
}

// What stands where a result is not: a stage adopted as complete whose outputs are not in this
// directory (they were made elsewhere) is no stage still to run.
std::string Absent(bool complete) { return complete ? "complete, no outputs" : "not run"; }

std::string Cell(const EvalFigures& f, size_t column) {
  if (!f.present || column >= f.successes.size()) return Absent(f.complete);
  const Interval ci = WilsonInterval(f.successes[column], f.episodes);
  return Format("%.0f%% [%.0f, %.0f]", 100.0 * f.successes[column] / f.episodes, 100 * ci.lo,
                100 * ci.hi);
}

/// Validation rows of a run's metrics.csv: (step, total loss).
LineSeries ValidationLoss(const std::string& run_dir, const std::string& name) {
  LineSeries series{name, {}, {}};
  std::ifstream in(fs::path(run_dir) / "metrics.csv");
  for (const MetricsRow& row : MetricsRow::ReadAll(in)) {
    if (row.split != "val") continue;
    series.x.push_back(static_cast<double>(row.step));
    series.y.push_back(row.total);
  }
  return series;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// trace.json of every traced episode of an analysis stage, in seed order.
std::vector<fs::path> Traces(const std::string& stage_dir) {
  std::vector<fs::path> traces;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::path(stage_dir) / "traces", ec)) {
    if (fs::exists(entry.path() / "trace.json")) traces.push_back(entry.path() / "trace.json");
  }
  std::sort(traces.begin(), traces.end());
  return traces;
}

/// The frames of a traced episode with the points drawn on them (colour per point) and their
/// predicted future trajectories, side by side: what the paper's attention figures show.
bool WriteAttentionMontage(const fs::path& trace_path, const std::string& title,
                           const fs::path& png) {
  const json trace = json::parse(ReadText(trace_path));
  static const cv::Scalar kColours[] = {{60, 60, 255},  {60, 220, 60},  {255, 140, 40},
                                        {40, 220, 255}, {255, 60, 220}, {255, 255, 90}};  // BGR
  constexpr int kScale = 3;
  std::vector<cv::Mat> tiles;
  for (const json& tick : trace["ticks"]) {
    if (!tick.contains("frame") || !tick.contains("points_px")) continue;
    cv::Mat frame =
        cv::imread((trace_path.parent_path() / tick["frame"].get<std::string>()).string());
    if (frame.empty()) continue;
    cv::resize(frame, frame, {}, kScale, kScale, cv::INTER_NEAREST);
    const json& points = tick["points_px"];
    for (size_t n = 0; n < points.size(); ++n) {
      const cv::Scalar colour = kColours[n % 6];
      if (tick.contains("future_px")) {
        std::vector<cv::Point> path;
        for (const json& step : tick["future_px"]) {
          path.emplace_back(static_cast<int>((step[n][0].get<double>() + 0.5) * kScale),
                            static_cast<int>((step[n][1].get<double>() + 0.5) * kScale));
        }
        cv::polylines(frame, path, false, colour, 1, cv::LINE_AA);
      }
      const cv::Point at(static_cast<int>((points[n][0].get<double>() + 0.5) * kScale),
                         static_cast<int>((points[n][1].get<double>() + 0.5) * kScale));
      cv::circle(frame, at, 6, colour, 2, cv::LINE_AA);
    }
    const std::string label = "tick " + std::to_string(tick["tick"].get<int>()) + ", stage " +
                              std::to_string(tick["stage"].get<int>());
    cv::putText(frame, label, {6, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255}, 1,
                cv::LINE_AA);
    tiles.push_back(frame);
    if (tiles.size() == 6) break;
  }
  if (tiles.empty()) return false;
  cv::Mat montage;
  cv::hconcat(tiles, montage);
  cv::Mat canvas(montage.rows + 24, montage.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  montage.copyTo(canvas(cv::Rect(0, 24, montage.cols, montage.rows)));
  cv::putText(canvas, title, {6, 17}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  return cv::imwrite(png.string(), canvas);
}

}  // namespace

void WriteReport(const Protocol& protocol) {
  const std::vector<StageStatus> statuses = ReadStatus(protocol);
  const fs::path out(protocol.output_dir);
  fs::create_directories(out);
  std::map<std::string, const StageStatus*> by_id;
  for (const StageStatus& s : statuses) by_id[s.stage.id] = &s;
  auto eval_of = [&](const std::string& task, const std::string& variant,
                     const std::string& leaf) -> EvalFigures {
    const auto it = by_id.find("eval " + task + "/" + variant + "/" + leaf);
    if (it == by_id.end()) return {};
    return ReadEval(it->second->stage, it->second->state == StageStatus::State::kComplete);
  };

  json results;
  results["protocol"] = protocol.name;
  results["protocol_hash"] = protocol.hash;
  std::ostringstream md;
  md << "# Experiment `" << protocol.name << "`\n\n"
     << "Protocol `" << protocol.source_path << "` (hash `" << protocol.hash.substr(0, 16)
     << "`). Success rates with 99% Wilson intervals; p: two-sided Fisher exact test on the "
        "final stage against msact. Generated by `msact-experiment report` from the stage "
        "outputs under `"
     << out.string() << "`.\n";

  for (const std::string& task : protocol.tasks) {
    md << "\n## " << task << "\n\n### Success (clean, " << protocol.evaluation.episodes
       << " episodes, seeds from " << protocol.evaluation.seed << ")\n\n";
    const EvalFigures* msact = nullptr;
    std::map<std::string, EvalFigures> clean;
    for (const VariantSpec& v : protocol.variants) clean[v.name] = eval_of(task, v.name, "clean");
    if (clean.count("msact") && clean["msact"].present) msact = &clean["msact"];
    std::vector<std::string> columns;
    for (const auto& [name, f] : clean) {
      if (f.present) columns = f.stage_names;
    }
    if (columns.empty()) columns = {"stage 1", "stage 2", "final"};
    md << "| variant |";
    for (const auto& c : columns) md << " " << c << " |";
    md << " p (final, vs msact) | response [ms] |\n|---|";
    for (size_t i = 0; i < columns.size(); ++i) md << "---|";
    md << "---|---|\n";
    for (const VariantSpec& v : protocol.variants) {
      const EvalFigures& f = clean[v.name];
      md << "| " << v.name << " |";
      for (size_t i = 0; i < columns.size(); ++i) md << " " << Cell(f, i) << " |";
      std::string p = "";
      if (f.present && msact != nullptr && v.name != "msact") {
        const size_t last = f.successes.size() - 1;
        const double pv = FisherExactTwoSided(msact->successes[last], msact->episodes,
                                              f.successes[last], f.episodes);
        p = Format("%.3g", pv);
        results["tasks"][task]["fisher_final_vs_msact"][v.name] = pv;
      }
      md << " " << p << " | " << (f.present ? Format("%.1f", f.mean_response_ms) : "") << " |\n";
      if (f.present) {
        json& r = results["tasks"][task]["clean"][v.name];
        r["episodes"] = f.episodes;
        r["mean_response_ms"] = f.mean_response_ms;
        for (size_t i = 0; i < f.successes.size(); ++i) {
          const Interval ci = WilsonInterval(f.successes[i], f.episodes);
          r["stages"][f.stage_names[i]] = {
              {"successes", f.successes[i]},
              {"rate", static_cast<double>(f.successes[i]) / f.episodes},
              {"wilson_99", {ci.lo, ci.hi}}};
        }
      }
    }

    if (!protocol.evaluation.conditions.empty()) {
      md << "\n### Final-stage success under visual disturbances\n\n| variant | clean |";
      for (const auto& [condition, episodes] : protocol.evaluation.conditions) {
        md << " " << condition << " (" << episodes << ") |";
      }
      md << "\n|---|---|";
      for (size_t i = 0; i < protocol.evaluation.conditions.size(); ++i) md << "---|";
      md << "\n";
      for (const VariantSpec& v : protocol.variants) {
        const EvalFigures& f = clean[v.name];
        md << "| " << v.name << " | "
           << (f.present ? Cell(f, f.successes.size() - 1) : Absent(f.complete)) << " |";
        for (const auto& [condition, episodes] : protocol.evaluation.conditions) {
          const EvalFigures d = eval_of(task, v.name, condition);
          const bool planned =
              std::find(v.conditions.begin(), v.conditions.end(), condition) != v.conditions.end();
          md << " "
             << (d.present ? Cell(d, d.successes.size() - 1)
                 : planned ? Absent(d.complete)
                           : "not planned")
             << " |";
          if (d.present) {
            results["tasks"][task]["disturbances"][condition][v.name] = {
                {"episodes", d.episodes}, {"final_successes", d.successes.back()}};
          }
        }
        md << "\n";
      }
    }

    // Attention drift and modality intensity, from the traced clean episodes.
    if (protocol.evaluation.analysis_episodes > 0) {
      md << "\n### Attention drift and modality intensity ("
         << protocol.evaluation.analysis_episodes << " traced clean episodes per variant)\n\n"
         << "Drift, in pixels of the " << protocol.demonstrations.image
         << " top image: jitter = mean |p_t - p_(t-1)| per point and tick; nearest = mean distance "
            "from a point to the nearest task object or gripper (projected by the sim); on = share "
            "of points within 5% of the image diagonal of one. Intensity I_m = sum of the last "
            "decoder layer's cross-attention over modality m's tokens / their number, mean over "
            "ticks.\n\n"
         << "| variant | jitter [px] | nearest [px] | on | I latent | I joints | I points | I "
            "camera |\n"
         << "|---|---|---|---|---|---|---|---|\n";
      std::string pictures;
      for (const VariantSpec& v : protocol.variants) {
        const auto it = by_id.find("eval " + task + "/" + v.name + "/analysis");
        if (it == by_id.end() || it->second->state != StageStatus::State::kComplete) {
          md << "| " << v.name << " | not run | | | | | | |\n";
          continue;
        }
        const std::vector<fs::path> traces = Traces(it->second->stage.dir);
        if (traces.empty()) {
          md << "| " << v.name << " | " << Absent(true) << " | | | | | | |\n";
          continue;
        }
        std::vector<DriftFigures> drifts;
        std::map<std::string, double> intensity;
        for (const fs::path& trace : traces) {
          const std::string text = ReadText(trace);
          IntensityFigures f;
          try {
            drifts.push_back(DriftOfTrace(text));
            f = IntensityOfTrace(text);
          } catch (const std::runtime_error& error) {
            throw std::runtime_error(trace.string() + ": " + error.what());
          }
          for (size_t m = 0; m < f.modalities.size(); ++m) {
            intensity[f.modalities[m]] += f.mean[m] / static_cast<double>(traces.size());
          }
        }
        const DriftFigures drift = MeanDrift(drifts);
        md << "| " << v.name << " | ";
        if (drift.ticks > 0) {
          md << Format("%.2f", drift.jitter_px) << " | " << Format("%.1f", drift.nearest_entity_px)
             << " | " << Format("%.0f%%", 100 * drift.on_entity_fraction) << " |";
          results["tasks"][task]["drift"][v.name] = {
              {"jitter_px", drift.jitter_px},
              {"nearest_entity_px", drift.nearest_entity_px},
              {"on_entity_fraction", drift.on_entity_fraction},
              {"ticks", drift.ticks}};
        } else {
          md << "no points | | |";
        }
        for (const char* m : {"latent", "joints", "points", "camera"}) {
          md << " " << (intensity.count(m) ? Format("%.4f", intensity[m]) : "") << " |";
          if (intensity.count(m)) results["tasks"][task]["intensity"][v.name][m] = intensity[m];
        }
        md << "\n";
        // Pictures of the traced episode that got furthest (the first of those): intensity over
        // the episode, points on frames.
        fs::path shown = traces.front();
        int shown_stage = -1;
        for (const fs::path& trace : traces) {
          int stage = 0;
          const json parsed = json::parse(ReadText(trace));  // outlives the loop over its ticks
          for (const json& tick : parsed["ticks"]) stage = std::max(stage, tick.value("stage", 0));
          if (stage > shown_stage) {
            shown_stage = stage;
            shown = trace;
          }
        }
        const IntensityFigures first = IntensityOfTrace(ReadText(shown));
        if (!first.ticks.empty()) {
          std::vector<LineSeries> curves;
          for (size_t m = 0; m < first.modalities.size(); ++m) {
            LineSeries curve{first.modalities[m], {}, {}};
            for (size_t t = 0; t < first.ticks.size(); ++t) {
              curve.x.push_back(first.ticks[t]);
              curve.y.push_back(first.per_tick[t][m]);
            }
            curves.push_back(curve);
          }
          PlotAxes axes{task + " / " + v.name + ": modality intensity over an episode",
                        "tick",
                        true,
                        0,
                        0,
                        false,
                        {}};
          // Where each stage is first reached (contacts flicker, the highest stage so far not).
          int reached = first.stages.empty() ? 0 : first.stages[0];
          for (size_t t = 1; t < first.stages.size(); ++t) {
            if (first.stages[t] > reached) {
              reached = first.stages[t];
              axes.x_marks.push_back(
                  {static_cast<double>(first.ticks[t]), "stage " + std::to_string(reached)});
            }
          }
          const std::string png = "intensity_" + task + "_" + v.name + ".png";
          WriteLinePlotPng((out / png).string(), curves, axes);
          pictures += "![" + v.name + " intensity](" + png + ") ";
        }
        const std::string montage = "attention_" + task + "_" + v.name + ".png";
        if (WriteAttentionMontage(
                shown, task + " / " + v.name + ": attention points and predicted trajectories",
                out / montage)) {
          pictures += "![" + v.name + " attention](" + montage + ") ";
        }
      }
      if (!pictures.empty()) md << "\n" << pictures << "\n";
    }

    // Success vs training step, and the validation loss, one curve per variant.
    std::vector<LineSeries> learning, losses;
    for (const VariantSpec& v : protocol.variants) {
      LineSeries curve{v.name, {}, {}};
      for (int64_t step : protocol.evaluation.series_steps) {
        const EvalFigures f = eval_of(task, v.name, CheckpointDirName(step));
        if (!f.present) continue;
        curve.x.push_back(static_cast<double>(step));
        curve.y.push_back(static_cast<double>(f.successes.back()) / f.episodes);
        results["tasks"][task]["series"][v.name][std::to_string(step)] = curve.y.back();
      }
      if (clean[v.name].present) {
        curve.x.push_back(static_cast<double>(v.training.steps));
        curve.y.push_back(static_cast<double>(clean[v.name].successes.back()) /
                          clean[v.name].episodes);
      }
      learning.push_back(curve);
      losses.push_back(ValidationLoss((out / "train" / task / v.name).string(), v.name));
      if (!losses.back().y.empty()) {
        results["tasks"][task]["final_validation_loss"][v.name] = losses.back().y.back();
      }
    }
    auto any_points = [](const std::vector<LineSeries>& series) {
      for (const LineSeries& s : series) {
        if (!s.x.empty()) return true;
      }
      return false;
    };
    if (any_points(learning) || any_points(losses)) {
      const std::string learning_png = "learning_" + task + ".png";
      const std::string loss_png = "loss_" + task + ".png";
      WriteLinePlotPng(
          (out / learning_png).string(), learning,
          {task + ": final-stage success vs training step", "step", false, 0, 1, true, {}});
      WriteLinePlotPng(
          (out / loss_png).string(), losses,
          {task + ": validation loss (L_rec + L_att, z = 0)", "step", true, 0, 0, false, {}});
      md << "\n### Learning\n\n![success vs step](" << learning_png << ") ![validation loss]("
         << loss_png << ")\n";
    }
  }

  md << "\n## Protocol\n\n- demonstrations: " << protocol.demonstrations.episodes
     << " scripted episodes per task, " << protocol.demonstrations.episode_ticks << " ticks, "
     << protocol.demonstrations.image << ", cameras";
  for (const auto& c : protocol.demonstrations.cameras) md << " " << c;
  md << "\n";
  for (const VariantSpec& v : protocol.variants) {
    const TrainingSettings& s = v.training;
    md << "- " << v.name << " (" << v.model << "): " << s.steps << " steps, batch " << s.batch
       << ", lr " << s.lr << " (backbone " << s.backbone_lr << ", attention " << s.attention_lr
       << "), weight decay " << s.weight_decay << ", kl " << s.kl_weight << ", L_att weight "
       << s.attention_loss_weight << ", " << s.precision << ", model "
       << (s.model_config.empty() ? std::string("the paper's")
                                  : fs::path(s.model_config).filename().string())
       << ", backbone "
       << (s.resnet18_weights.empty() ? std::string("from random weights (no ImageNet file)")
                                      : "from " + s.resnet18_weights)
       << "\n";
  }
  md << "- evaluation: " << protocol.evaluation.mode << ", " << protocol.evaluation.episode_ticks
     << " ticks per episode, policy " << protocol.evaluation.precision << " on "
     << protocol.evaluation.device
     << "\n\n### Stages\n\n| stage | state | done | wall time | build |\n"
     << "|---|---|---|---|---|\n";
  for (const StageStatus& s : statuses) {
    md << "| " << s.stage.id << " | " << StageStateName(s.state) << " | " << s.done << "/"
       << s.total << " | " << (s.wall_s > 0 ? ProgressBar::FormatDuration(s.wall_s) : "") << " | "
       << s.build << " |\n";
    results["stages"].push_back({{"id", s.stage.id},
                                 {"state", StageStateName(s.state)},
                                 {"done", s.done},
                                 {"total", s.total},
                                 {"wall_s", s.wall_s},
                                 {"build", s.build}});
  }
  std::ofstream(out / "report.md") << md.str();
  std::ofstream(out / "results.json") << results.dump(2) << "\n";
}

}  // namespace msact::experiment
