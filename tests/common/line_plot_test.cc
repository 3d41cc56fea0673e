#include "services/common/line_plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "tests/common/test_support.h"

namespace msact {
namespace {

// The colours of the first two series, BGR.
const cv::Vec3b kFirst(200, 60, 30), kSecond(40, 150, 40);

// Pixels within 40 of `colour` in every channel (anti-aliasing blends the edges) in columns
// [x_begin, x_end); their mean row in *mean_row.
int CountNear(const cv::Mat& image, const cv::Vec3b& colour, int x_begin, int x_end,
              double* mean_row = nullptr) {
  int count = 0;
  double rows = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = x_begin; x < x_end; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      if (std::abs(p[0] - colour[0]) < 40 && std::abs(p[1] - colour[1]) < 40 &&
          std::abs(p[2] - colour[2]) < 40) {
        ++count;
        rows += y;
      }
    }
  }
  if (mean_row != nullptr) *mean_row = count > 0 ? rows / count : -1;
  return count;
}

class LinePlotTest : public ::testing::Test {
 protected:
  testing::ScopedTempDir dir_{"msact_line_plot"};
  std::string path_ = dir_ / "plot.png";
};

TEST_F(LinePlotTest, ACurveIsDrawnWhereItsValuesPutItOnTheAxes) {
  PlotAxes axes;
  axes.log_y = false;
  axes.y_min = 0;
  axes.y_max = 1;
  // A level line at half the y range, and a NaN that must not break it.
  LineSeries level{"level", {0, 5, 10, 15}, {0.5, 0.5, std::nan(""), 0.5}};
  WriteLinePlotPng(path_, {level}, axes, 600, 400);
  const cv::Mat image = cv::imread(path_);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 600);
  EXPECT_EQ(image.rows, 400);
  double mean_row = 0;
  // The left half holds the curve only (the legend is at the right).
  EXPECT_GT(CountNear(image, kFirst, 0, 300, &mean_row), 50);
  EXPECT_NEAR(mean_row, 200, 3);  // half-way up a plot centred in the image
}

TEST_F(LinePlotTest, ALogPlotLeavesOutValuesItCannotPlaceAndSeriesWithNone) {
  LineSeries loss{"loss", {0, 1, 2}, {1.0, 0.1, 0.01}};
  LineSeries unplaceable{"zero", {0, 1, 2}, {0, -1, std::numeric_limits<double>::infinity()}};
  WriteLinePlotPng(path_, {loss, unplaceable}, PlotAxes{}, 600, 400);
  const cv::Mat image = cv::imread(path_);
  ASSERT_FALSE(image.empty());
  EXPECT_GT(CountNear(image, kFirst, 0, image.cols), 50);
  EXPECT_EQ(CountNear(image, kSecond, 0, image.cols), 0);  // not drawn, no legend entry
}

TEST_F(LinePlotTest, AnEmptyPlotIsStillAPictureAndAnUnwritablePathThrows) {
  WriteLinePlotPng(path_, {}, PlotAxes{}, 300, 200);
  EXPECT_FALSE(cv::imread(path_).empty());
  EXPECT_THROW(WriteLinePlotPng(dir_ / "absent/plot.png", {}, PlotAxes{}), std::runtime_error);
}

}  // namespace
}  // namespace msact
