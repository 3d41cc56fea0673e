#pragma once

#include <string>
#include <utility>
#include <vector>

namespace msact {

/// One named curve of a line plot: (x, y) pairs.
struct LineSeries {
  std::string name;
  std::vector<double> x;
  std::vector<double> y;
};

/// Axes of a line plot.
struct PlotAxes {
  std::string title;
  std::string x_label = "step";
  /// Log-scale y (losses): only values > 0 are drawn, with a grid line per decade.
  bool log_y = true;
  /// Linear y range; y_min >= y_max: the data's range.
  double y_min = 0;
  double y_max = 0;
  bool markers = false;  ///< a dot on every point (few points: success rates per checkpoint)
  /// Vertical lines at these x, labelled (e.g. where an episode reaches a task stage).
  std::vector<std::pair<double, std::string>> x_marks;
};

/// Draws the curves with a legend and writes a PNG (OpenCV). Series with no points are skipped;
/// non-finite values are left out. @throws std::runtime_error when writing fails.
void WriteLinePlotPng(const std::string& path, const std::vector<LineSeries>& series,
                      const PlotAxes& axes = {}, int width_px = 900, int height_px = 500);

}  // namespace msact
