#include "services/sim/visual_disturbance.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>

#include "services/sim/aloha_sim.h"
#include "services/sim/offscreen_renderer.h"

namespace msact::sim {
namespace {

constexpr int kWidth = 160, kHeight = 120;

/// One sim of the transfer-cube scene under a disturbance, rendering its top camera.
struct DisturbedSim {
  explicit DisturbedSim(Disturbance d)
      : sim(SceneSource{"", ArmDrive::kJointPosition, d}, TaskId::kTransferCube,
            RobotConfig::OriginalAloha()),
        renderer(sim.model(), kWidth, kHeight) {}
  Image Frame(uint64_t seed, int ticks = 0) {
    sim.Reset(seed);
    for (int i = 0; i < ticks; ++i) sim.Step();
    Image image;
    renderer.Render(sim.data(), sim.CameraId("top"), kWidth, kHeight, &image);
    return image;
  }
  AlohaSim sim;
  OffscreenRenderer renderer;
};

std::array<double, 3> MeanColour(const Image& image) {
  std::array<double, 3> sum{};
  for (size_t i = 0; i < image.data.size(); ++i) sum[i % 3] += image.data[i];
  for (double& s : sum) s /= static_cast<double>(image.data.size() / 3);
  return sum;
}

/// Pixels within `tolerance` (sum of channel differences) of an RGB colour.
int PixelsNear(const Image& image, std::array<int, 3> rgb, int tolerance) {
  int count = 0;
  for (size_t i = 0; i + 2 < image.data.size(); i += 3) {
    int distance = 0;
    for (int c = 0; c < 3; ++c) distance += std::abs(image.data[i + c] - rgb[c]);
    count += distance <= tolerance ? 1 : 0;
  }
  return count;
}

int DifferingPixels(const Image& a, const Image& b) {
  int count = 0;
  for (size_t i = 0; i + 2 < a.data.size(); i += 3) {
    int distance = 0;
    for (int c = 0; c < 3; ++c) distance += std::abs(a.data[i + c] - b.data[i + c]);
    count += distance > 30 ? 1 : 0;
  }
  return count;
}

TEST(VisualDisturbanceTest, ParsesEveryNameAndRefusesOthers) {
  for (Disturbance d : {Disturbance::kNone, Disturbance::kDistractor, Disturbance::kTint,
                        Disturbance::kLowLight, Disturbance::kOccluder}) {
    EXPECT_EQ(ParseDisturbance(DisturbanceName(d)), d);
  }
  EXPECT_EQ(ParseDisturbance("clean"), Disturbance::kNone);
  EXPECT_THROW(ParseDisturbance("fog"), std::invalid_argument);
}

TEST(VisualDisturbanceTest, EachChangesTheImageAsSpecifiedAndIsTheSameForASeed) {
  DisturbedSim clean(Disturbance::kNone);
  const Image reference = clean.Frame(3);
  const std::array<double, 3> reference_colour = MeanColour(reference);

  DisturbedSim distractor(Disturbance::kDistractor);
  const Image with_objects = distractor.Frame(3);
  // The yellow cylinder and green sphere stand on the table, and only there.
  EXPECT_GT(PixelsNear(with_objects, {242, 217, 26}, 120), 5);
  EXPECT_GT(PixelsNear(with_objects, {26, 204, 77}, 120), 5);
  EXPECT_EQ(PixelsNear(reference, {242, 217, 26}, 120), 0);
  EXPECT_GT(DifferingPixels(with_objects, reference), 40);
  EXPECT_EQ(distractor.Frame(3).data, with_objects.data);
  EXPECT_NE(distractor.Frame(4).data, with_objects.data);

  DisturbedSim dark(Disturbance::kLowLight);
  const std::array<double, 3> dark_colour = MeanColour(dark.Frame(3));
  for (int c = 0; c < 3; ++c) EXPECT_LT(dark_colour[c], 0.8 * reference_colour[c]) << c;

  // Tint: some seeds warm (red over blue rises), others cool (falls).
  DisturbedSim tint(Disturbance::kTint);
  int warm = 0, cool = 0;
  const double reference_ratio = reference_colour[0] / reference_colour[2];
  for (uint64_t seed = 0; seed < 8; ++seed) {
    const std::array<double, 3> colour = MeanColour(tint.Frame(seed));
    const double ratio = colour[0] / colour[2];
    warm += ratio > 1.2 * reference_ratio ? 1 : 0;
    cool += ratio < 0.8 * reference_ratio ? 1 : 0;
  }
  EXPECT_GT(warm, 0);
  EXPECT_GT(cool, 0);
  EXPECT_EQ(warm + cool, 8);

  // The occluder crosses the view: over one sweep it covers different parts of the image.
  DisturbedSim occluder(Disturbance::kOccluder);
  int frames_with_skin = 0;
  Image previous;
  int moved = 0;
  for (int ticks : {0, 25, 50, 75, 100, 125, 150, 175}) {
    const Image frame = occluder.Frame(3, ticks);
    frames_with_skin += PixelsNear(frame, {222, 173, 140}, 150) > 50 ? 1 : 0;
    if (!previous.data.empty()) moved += DifferingPixels(frame, previous) > 50 ? 1 : 0;
    previous = frame;
  }
  EXPECT_GE(frames_with_skin, 3);
  EXPECT_GE(moved, 3);
  EXPECT_EQ(occluder.Frame(3, 40).data, occluder.Frame(3, 40).data);
}

TEST(VisualDisturbanceTest, PhysicsAndRewardAreUntouched) {
  AlohaSim clean({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  for (Disturbance d : {Disturbance::kDistractor, Disturbance::kOccluder, Disturbance::kTint}) {
    SCOPED_TRACE(DisturbanceName(d));
    AlohaSim disturbed({"", ArmDrive::kJointPosition, d}, TaskId::kTransferCube,
                       RobotConfig::OriginalAloha());
    clean.Reset(5);
    disturbed.Reset(5);
    std::array<double, 14> command = clean.State().position;
    command[0] += 0.3;  // swing the left waist through where the objects may stand
    command[7] -= 0.3;
    clean.SetCommand(command.data());
    disturbed.SetCommand(command.data());
    for (int i = 0; i < 60; ++i) {
      clean.Step();
      disturbed.Step();
    }
    EXPECT_EQ(clean.State().position, disturbed.State().position);
    EXPECT_EQ(clean.ObjectPoses(), disturbed.ObjectPoses());
    EXPECT_EQ(clean.max_reward_stage(), disturbed.max_reward_stage());
  }
}

TEST(VisualDisturbanceTest, SceneFilesCannotTakeAddedObjects) {
  AlohaSim sim({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  EXPECT_THROW(VisualDisturbance(Disturbance::kDistractor, const_cast<mjModel*>(sim.model())),
               std::runtime_error);
  EXPECT_NO_THROW(VisualDisturbance(Disturbance::kLowLight, const_cast<mjModel*>(sim.model())));
}

}  // namespace
}  // namespace msact::sim
