#include "services/sim/offscreen_renderer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "services/sim/aloha_sim.h"

namespace msact::sim {
namespace {

double Variance(const Image& image) {
  double sum = 0, sum_sq = 0;
  for (uint8_t v : image.data) {
    sum += v;
    sum_sq += static_cast<double>(v) * v;
  }
  const double n = static_cast<double>(image.data.size());
  return sum_sq / n - (sum / n) * (sum / n);
}

int DifferingPixels(const Image& a, const Image& b) {
  int count = 0;
  for (size_t i = 0; i < a.data.size(); i += 3) {
    if (std::abs(a.data[i] - b.data[i]) + std::abs(a.data[i + 1] - b.data[i + 1]) +
            std::abs(a.data[i + 2] - b.data[i + 2]) >
        30) {
      ++count;
    }
  }
  return count;
}

TEST(OffscreenRendererTest, EveryCameraRendersANonBlankImageThatSeesTheObjectMove) {
  AlohaSim sim({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  sim.Reset(0);
  OffscreenRenderer dut(sim.model(), 640, 480);
  for (const char* camera : {"top", "front", "left_wrist", "right_wrist"}) {
    SCOPED_TRACE(camera);
    Image before;
    dut.Render(sim.data(), sim.CameraId(camera), 160, 120, &before);
    ASSERT_EQ(before.width, 160);
    ASSERT_EQ(before.height, 120);
    EXPECT_GT(Variance(before), 50.0) << "blank image";
  }
  // Move the box across the table: the top and front views change where it was and is.
  for (const char* camera : {"top", "front"}) {
    SCOPED_TRACE(camera);
    sim.SetObjectPoses({{0.15, 0.45, 0.02, 1, 0, 0, 0}});
    Image before, after;
    dut.Render(sim.data(), sim.CameraId(camera), 160, 120, &before);
    sim.SetObjectPoses({{-0.15, 0.65, 0.02, 1, 0, 0, 0}});
    dut.Render(sim.data(), sim.CameraId(camera), 160, 120, &after);
    EXPECT_GT(DifferingPixels(before, after), 20);
  }
  // Full resolution works and sizes beyond the buffer are refused.
  Image full;
  dut.Render(sim.data(), sim.CameraId("top"), 640, 480, &full);
  EXPECT_EQ(full.data.size(), 640u * 480u * 3u);
  EXPECT_THROW(dut.Render(sim.data(), sim.CameraId("top"), 5000, 480, &full),
               std::invalid_argument);
  EXPECT_THROW(dut.Render(sim.data(), 99, 64, 48, &full), std::invalid_argument);
}

// #15.11: the buffers follow the images, not the model's offscreen size: ACT's 4096 px shadow
// map for 640-px-wide images made every small frame pay for a full-size shadow pass.
TEST(OffscreenRendererTest, BufferAndShadowMapAreSizedToTheImages) {
  AlohaSim sim({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  sim.Reset(0);
  const mjModel* model = sim.model();
  const int model_shadow = model->vis.quality.shadowsize;
  const int model_width = model->vis.global.offwidth;
  ASSERT_GE(model_shadow, 1024);
  {
    OffscreenRenderer at_model_size(model, model_width, model->vis.global.offheight);
    EXPECT_EQ(at_model_size.shadow_size_px(), model_shadow) << "the model's own size: unchanged";
    EXPECT_EQ(at_model_size.msaa_samples(), model->vis.quality.offsamples);
  }
  OffscreenRenderer small(model, model_width / 8, model->vis.global.offheight / 8, 0);
  EXPECT_EQ(small.max_width(), model_width / 8);
  EXPECT_EQ(small.shadow_size_px(), std::max(256, model_shadow / 8));
  EXPECT_EQ(small.msaa_samples(), 0);
  Image frame;
  small.Render(sim.data(), sim.CameraId("top"), model_width / 8, model->vis.global.offheight / 8,
               &frame);
  EXPECT_GT(Variance(frame), 50.0) << "blank image";
  EXPECT_THROW(small.Render(sim.data(), sim.CameraId("top"), model_width / 4, 48, &frame),
               std::invalid_argument);
}

// The smaller buffer changes no pixel: the experiments' evaluations rendered with the model's
// buffer before it, and the frames a policy sees must not depend on the build.
TEST(OffscreenRendererTest, AnImageSizedBufferRendersTheSamePixelsAsTheModelsBuffer) {
  AlohaSim sim({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  sim.Reset(3);
  const mjModel* model = sim.model();
  OffscreenRenderer full(model, model->vis.global.offwidth, model->vis.global.offheight);
  OffscreenRenderer sized(model, 160, 120);
  for (const char* camera : {"top", "front"}) {
    Image a, b;
    full.Render(sim.data(), sim.CameraId(camera), 160, 120, &a);
    sized.Render(sim.data(), sim.CameraId(camera), 160, 120, &b);
    EXPECT_EQ(a.data, b.data) << camera;
  }
}

}  // namespace
}  // namespace msact::sim
