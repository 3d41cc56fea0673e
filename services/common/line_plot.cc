#include "services/common/line_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace msact {
namespace {

constexpr int kMarginLeftPx = 70;
constexpr int kMarginPx = 30;
const cv::Scalar kColours[] = {{200, 60, 30},  {40, 150, 40},  {30, 30, 210},
                               {160, 40, 160}, {20, 140, 200}, {90, 90, 90}};  // BGR
const cv::Scalar kBlack(0, 0, 0);

void Text(cv::Mat* image, const std::string& text, cv::Point at, const cv::Scalar& colour = kBlack,
          double scale = 0.45) {
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

}  // namespace

void WriteLinePlotPng(const std::string& path, const std::vector<LineSeries>& series,
                      const PlotAxes& axes, int width_px, int height_px) {
  cv::Mat image(height_px, width_px, CV_8UC3, cv::Scalar(255, 255, 255));
  auto drawn = [&](double y) { return std::isfinite(y) && (!axes.log_y || y > 0); };
  auto scaled = [&](double y) { return axes.log_y ? std::log10(y) : y; };
  double min_x = std::numeric_limits<double>::max(), max_x = -min_x;
  double min_y = std::numeric_limits<double>::max(), max_y = -min_y;
  for (const auto& s : series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!drawn(s.y[i]) || !std::isfinite(s.x[i])) continue;
      min_x = std::min(min_x, s.x[i]);
      max_x = std::max(max_x, s.x[i]);
      min_y = std::min(min_y, scaled(s.y[i]));
      max_y = std::max(max_y, scaled(s.y[i]));
    }
  }
  const cv::Rect plot(kMarginLeftPx, kMarginPx, width_px - kMarginLeftPx - kMarginPx,
                      height_px - 2 * kMarginPx);
  cv::rectangle(image, plot, kBlack);
  if (!axes.title.empty()) Text(&image, axes.title, {plot.x, kMarginPx - 10}, kBlack, 0.55);
  if (max_x >= min_x && max_y >= min_y) {
    if (axes.log_y) {
      min_y = std::floor(min_y);
      max_y = std::max(std::ceil(max_y), min_y + 1);
    } else if (axes.y_min < axes.y_max) {
      min_y = axes.y_min;
      max_y = axes.y_max;
    } else if (max_y - min_y < 1e-12) {
      max_y = min_y + 1;
    }
    const double x_span = std::max(1e-12, max_x - min_x);
    auto to_px = [&](double x, double y) {
      return cv::Point(plot.x + static_cast<int>((x - min_x) / x_span * plot.width),
                       plot.y + plot.height -
                           static_cast<int>((scaled(y) - min_y) / (max_y - min_y) * plot.height));
    };
    const int grid_lines = axes.log_y ? static_cast<int>(max_y - min_y) : 4;
    for (int k = 0; k <= grid_lines; ++k) {
      const double level = min_y + (max_y - min_y) * k / grid_lines;
      const int y = plot.y + plot.height - static_cast<int>(plot.height * k / grid_lines);
      cv::line(image, {plot.x, y}, {plot.x + plot.width, y}, cv::Scalar(220, 220, 220));
      char label[32];
      if (axes.log_y) {
        std::snprintf(label, sizeof(label), "1e%+d", static_cast<int>(std::lround(level)));
      } else {
        std::snprintf(label, sizeof(label), "%.3g", level);
      }
      Text(&image, label, {4, y + 5});
    }
    for (const auto& [x, label] : axes.x_marks) {
      if (x < min_x || x > max_x) continue;
      const int px = to_px(x, axes.log_y ? std::pow(10.0, min_y) : min_y).x;
      for (int y = plot.y; y < plot.y + plot.height; y += 8) {
        cv::line(image, {px, y}, {px, std::min(y + 4, plot.y + plot.height)},
                 cv::Scalar(120, 120, 120));
      }
      Text(&image, label, {px + 3, plot.y + plot.height - 6}, cv::Scalar(90, 90, 90), 0.4);
    }
    char x_label[96];
    std::snprintf(x_label, sizeof(x_label), "%s %.0f .. %.0f", axes.x_label.c_str(), min_x, max_x);
    Text(&image, x_label, {plot.x, height_px - 8});
    int legend_y = plot.y + 18;
    for (size_t k = 0; k < series.size(); ++k) {
      const auto& s = series[k];
      const cv::Scalar colour = kColours[k % (sizeof(kColours) / sizeof(kColours[0]))];
      std::vector<cv::Point> points;
      for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (drawn(s.y[i]) && std::isfinite(s.x[i])) points.push_back(to_px(s.x[i], s.y[i]));
      }
      if (points.empty()) continue;
      cv::polylines(image, points, false, colour, axes.markers ? 2 : 1, cv::LINE_AA);
      if (axes.markers) {
        for (const cv::Point& p : points) cv::circle(image, p, 4, colour, cv::FILLED, cv::LINE_AA);
      }
      Text(&image, s.name, {plot.x + plot.width - 170, legend_y}, colour, 0.5);
      legend_y += 18;
    }
  }
  if (!cv::imwrite(path, image)) throw std::runtime_error("cannot write " + path);
}

}  // namespace msact
