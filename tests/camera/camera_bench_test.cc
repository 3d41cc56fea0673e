#include "services/camera/camera_bench.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <sstream>

#include "services/common/robot_spec.h"
#include "tests/common/test_support.h"

namespace msact::camera {
namespace {

// The published and received counts of `camera`'s row in the table of the section that starts
// with `heading`; false when there is no such row.
bool RowCounts(const std::string& report, const std::string& heading, const std::string& camera,
               long long* published, long long* received) {
  const size_t section = report.find(heading);
  if (section == std::string::npos) return false;
  std::istringstream lines(report.substr(section));
  for (std::string line; std::getline(lines, line);) {
    char name[32] = {};
    if (std::sscanf(line.c_str(), "%31s %lld %lld", name, published, received) == 3 &&
        name == camera) {
      return true;
    }
  }
  return false;
}

TEST(CameraBenchTest, EveryEncodingAndCameraGetsARowOfWhatWasPublishedAndReceived) {
  BenchOptions options;
  options.num_cameras = 2;
  options.rate_hz = 25;
  options.width_px = 128;  // the smallest test pattern
  options.height_px = 96;
  options.duration_s = 0.6;
  options.lcm_url = msact::testing::UniqueUdpmUrl(47000);
  std::ostringstream out;
  ASSERT_EQ(RunBench(options, out), 0) << out.str();
  const std::string report = out.str();
  for (const char* heading : {"== jpeg q90, 2 pattern cameras 96x128 @ 25 Hz",
                              "== rgb8, 2 pattern cameras 96x128 @ 25 Hz"}) {
    for (int c = 0; c < 2; ++c) {
      const std::string camera = aloha::CameraNames()[c];
      long long published = -1, received = -1;
      ASSERT_TRUE(RowCounts(report, heading, camera, &published, &received))
          << heading << " " << camera << "\n"
          << report;
      EXPECT_GT(published, 5) << heading << " " << camera;  // about 15 in 0.6 s
      EXPECT_GT(received, 0) << heading << " " << camera;
      EXPECT_LE(received, published) << heading << " " << camera;
    }
  }
  EXPECT_NE(report.find("frames lost in total"), std::string::npos) << report;
}

TEST(CameraBenchTest, ImpossibleOptionsAreRefusedBeforeAnythingRuns) {
  BenchOptions options;
  options.num_cameras = 5;
  std::ostringstream out;
  EXPECT_EQ(RunBench(options, out), 1);
  EXPECT_NE(out.str().find("--cameras must be 1..4"), std::string::npos) << out.str();
  options.num_cameras = 1;
  options.duration_s = 0;
  EXPECT_EQ(RunBench(options, out), 1);
}

}  // namespace
}  // namespace msact::camera
