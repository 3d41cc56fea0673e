#pragma once

#include <map>
#include <string>
#include <vector>

namespace msact::experiment {

/// Attention drift of one traced episode (msact-sim eval --trace-dir), over the ticks whose
/// points arrived. Pixels of the traced camera's image.
struct DriftFigures {
  int ticks = 0;  ///< ticks with points
  /// Frame-to-frame jitter: mean over consecutive ticks and points of |p_t - p_(t-1)| [px].
  double jitter_px = 0;
  /// Mean over ticks and points of the distance to the nearest task object or gripper [px].
  double nearest_entity_px = 0;
  /// Share of (tick, point) pairs within `on_entity_radius_px` of a task object or gripper.
  double on_entity_fraction = 0;
};

/// How far from anything that matters counts as "off": 5% of the image diagonal (10 px at
/// 160x120).
double OnEntityRadiusPx(int width_px, int height_px);

/// Modality intensity of one traced episode: the mean I_m per modality over its ticks, overall
/// and per reward stage (the paper's modality analysis).
struct IntensityFigures {
  std::vector<std::string> modalities;
  std::vector<double> mean;                          ///< per modality
  std::map<int, std::vector<double>> mean_by_stage;  ///< stage -> per modality
  std::vector<int> ticks;                            ///< ticks with intensities
  std::vector<std::vector<double>> per_tick;         ///< per tick in `ticks`, per modality
  std::vector<int> stages;                           ///< reward stage per tick in `ticks`
};

/// Reads one trace.json. @throws std::runtime_error on a file that is not a trace.
DriftFigures DriftOfTrace(const std::string& trace_json_text);
IntensityFigures IntensityOfTrace(const std::string& trace_json_text);

/// Averages of several episodes' figures (episodes without points or intensities are skipped).
DriftFigures MeanDrift(const std::vector<DriftFigures>& episodes);

}  // namespace msact::experiment
