#include "services/sim/camera_projection.h"

#include <gtest/gtest.h>

#include "services/sim/aloha_sim.h"
#include "services/sim/offscreen_renderer.h"

namespace msact::sim {
namespace {

TEST(CameraProjectionTest, TheBoxAppearsWhereItsCentreProjects) {
  AlohaSim sim({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  OffscreenRenderer renderer(sim.model(), 320, 240);
  for (uint64_t seed : {0, 7, 21}) {
    for (const char* camera : {"top", "front"}) {
      SCOPED_TRACE(std::string(camera) + " seed " + std::to_string(seed));
      sim.Reset(seed);
      const int id = sim.CameraId(camera);
      Image frame;
      renderer.Render(sim.data(), id, 320, 240, &frame);
      // The centroid of the box's red pixels.
      double sum_x = 0, sum_y = 0;
      int count = 0;
      for (int row = 0; row < frame.height; ++row) {
        for (int col = 0; col < frame.width; ++col) {
          const uint8_t* p = &frame.data[(row * frame.width + col) * 3];
          if (p[0] > p[1] + 80 && p[0] > p[2] + 80) {
            sum_x += col + 0.5;
            sum_y += row + 0.5;
            ++count;
          }
        }
      }
      ASSERT_GT(count, 3);
      const auto px =
          ProjectToImage(sim.model(), sim.data(), id, 320, 240, sim.ObjectPoses()[0].data());
      ASSERT_TRUE(px.has_value());
      EXPECT_NEAR((*px)[0], sum_x / count, 2.0);
      EXPECT_NEAR((*px)[1], sum_y / count, 2.0);
    }
  }
  // A point behind the camera has no image.
  const int top = sim.CameraId("top");
  const double above[3] = {sim.data()->cam_xpos[3 * top], sim.data()->cam_xpos[3 * top + 1], 2.0};
  EXPECT_FALSE(ProjectToImage(sim.model(), sim.data(), top, 320, 240, above).has_value());
}

}  // namespace
}  // namespace msact::sim
