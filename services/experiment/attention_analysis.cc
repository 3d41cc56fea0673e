#include "services/experiment/attention_analysis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace msact::experiment {
namespace {

using nlohmann::json;

json Parse(const std::string& text) {
  try {
    json j = json::parse(text);
    if (!j.contains("ticks") || !j["ticks"].is_array()) throw std::runtime_error("no ticks");
    return j;
  } catch (const std::exception& error) {
    throw std::runtime_error(std::string("not an episode trace: ") + error.what());
  }
}

double Distance(const json& a, const json& b) {
  return std::hypot(a[0].get<double>() - b[0].get<double>(),
                    a[1].get<double>() - b[1].get<double>());
}

}  // namespace

double OnEntityRadiusPx(int width_px, int height_px) {
  return 0.05 * std::hypot(width_px, height_px);
}

DriftFigures DriftOfTrace(const std::string& text) {
  const json trace = Parse(text);
  const double radius = OnEntityRadiusPx(trace.value("width", 0), trace.value("height", 0));
  DriftFigures f;
  double jitter_sum = 0, nearest_sum = 0;
  int64_t jitter_n = 0, point_n = 0, on_n = 0;
  const json* previous = nullptr;
  for (const json& tick : trace["ticks"]) {
    if (!tick.contains("points_px")) {
      previous = nullptr;
      continue;
    }
    const json& points = tick["points_px"];
    ++f.ticks;
    for (size_t i = 0; i < points.size(); ++i) {
      if (previous != nullptr && i < previous->size()) {
        jitter_sum += Distance(points[i], (*previous)[i]);
        ++jitter_n;
      }
      double nearest = std::numeric_limits<double>::infinity();
      for (const char* kind : {"objects_px", "grippers_px"}) {
        for (const json& entity : tick.value(kind, json::array())) {
          if (entity[0].get<double>() < 0) continue;  // behind the camera
          nearest = std::min(nearest, Distance(points[i], entity));
        }
      }
      if (std::isfinite(nearest)) {
        nearest_sum += nearest;
        on_n += nearest <= radius ? 1 : 0;
        ++point_n;
      }
    }
    previous = &points;
  }
  f.jitter_px = jitter_n > 0 ? jitter_sum / jitter_n : 0;
  f.nearest_entity_px = point_n > 0 ? nearest_sum / point_n : 0;
  f.on_entity_fraction = point_n > 0 ? static_cast<double>(on_n) / point_n : 0;
  return f;
}

IntensityFigures IntensityOfTrace(const std::string& text) {
  const json trace = Parse(text);
  IntensityFigures f;
  f.modalities = trace.value("modality_names", std::vector<std::string>{});
  const size_t m = f.modalities.size();
  f.mean.assign(m, 0);
  std::map<int, int> stage_ticks;
  for (const json& tick : trace["ticks"]) {
    if (!tick.contains("intensity") || tick["intensity"].size() != m) continue;
    const std::vector<double> values = tick["intensity"].get<std::vector<double>>();
    const int stage = tick.value("stage", 0);
    f.ticks.push_back(tick.value("tick", 0));
    f.stages.push_back(stage);
    f.per_tick.push_back(values);
    auto& by_stage = f.mean_by_stage[stage];
    by_stage.resize(m, 0);
    for (size_t i = 0; i < m; ++i) {
      f.mean[i] += values[i];
      by_stage[i] += values[i];
    }
    ++stage_ticks[stage];
  }
  for (size_t i = 0; i < m && !f.ticks.empty(); ++i)
    f.mean[i] /= static_cast<double>(f.ticks.size());
  for (auto& [stage, values] : f.mean_by_stage) {
    for (double& v : values) v /= stage_ticks[stage];
  }
  return f;
}

DriftFigures MeanDrift(const std::vector<DriftFigures>& episodes) {
  DriftFigures mean;
  int n = 0;
  for (const DriftFigures& e : episodes) {
    if (e.ticks == 0) continue;
    mean.ticks += e.ticks;
    mean.jitter_px += e.jitter_px;
    mean.nearest_entity_px += e.nearest_entity_px;
    mean.on_entity_fraction += e.on_entity_fraction;
    ++n;
  }
  if (n > 0) {
    mean.jitter_px /= n;
    mean.nearest_entity_px /= n;
    mean.on_entity_fraction /= n;
  }
  return mean;
}

}  // namespace msact::experiment
