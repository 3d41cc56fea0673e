#include "services/sim/scripted_policy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace msact::sim {
namespace {

constexpr double kTol = 1e-12;

void ExpectPosition(const EeTarget& target, const std::array<double, 3>& expected,
                    const std::string& what) {
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(target.position[k], expected[k], kTol) << what << " " << k;
}

class ScriptedPolicyTest : public ::testing::Test {
 protected:
  ScriptedPolicyTest() {
    left_.position = {-0.2, 0.5, 0.4};
    right_.position = {0.2, 0.5, 0.4};
    right_.quaternion = {1, 0, 0, 0};
  }
  EeTarget left_, right_;
  const ObjectPose box_ = {0.1, 0.45, 0.02, 1, 0, 0, 0};
  const ObjectPose peg_ = {0.15, 0.55, 0.01, 1, 0, 0, 0};
  const ObjectPose socket_ = {-0.15, 0.5, 0.02, 1, 0, 0, 0};
};

TEST_F(ScriptedPolicyTest, StartsAtTheStartPosesWithClosedGrippersAndHoldsTheLastWaypoint) {
  for (const TaskId task : {TaskId::kTransferCube, TaskId::kInsertion}) {
    const ScriptedTrajectory dut(task, {box_, socket_}, left_, right_);
    for (int arm = 0; arm < 2; ++arm) {
      const EeTarget& start = arm == 0 ? left_ : right_;
      for (const int tick : {-5, 0}) {
        const EeTarget at = dut.At(arm, tick);
        EXPECT_EQ(at.position, start.position);
        EXPECT_EQ(at.quaternion, start.quaternion);
        EXPECT_EQ(at.gripper, 0);
      }
      const auto& waypoints = dut.waypoints(arm);
      for (size_t i = 1; i < waypoints.size(); ++i) {
        EXPECT_GT(waypoints[i].tick, waypoints[i - 1].tick) << "waypoint " << i;
      }
      EXPECT_EQ(waypoints.back().tick, ScriptedTrajectory::kEpisodeTicks);
      const EeTarget last = dut.At(arm, ScriptedTrajectory::kEpisodeTicks);
      const EeTarget later = dut.At(arm, 10 * ScriptedTrajectory::kEpisodeTicks);
      EXPECT_EQ(later.position, last.position);
      EXPECT_EQ(later.gripper, last.gripper);
    }
  }
}

// Between waypoints the target moves linearly in position, quaternion and gripper opening.
TEST_F(ScriptedPolicyTest, TargetsAreInterpolatedLinearlyBetweenWaypoints) {
  const ScriptedTrajectory dut(TaskId::kTransferCube, {box_}, left_, right_);
  // Left arm: from its start (tick 0) to the approach of the meet point (tick 100).
  const EeTarget half = dut.At(0, 50);
  const EeTarget approach = dut.At(0, 100);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(half.position[k], 0.5 * (left_.position[k] + approach.position[k]), kTol);
  }
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(half.quaternion[k], 0.5 * (left_.quaternion[k] + approach.quaternion[k]), kTol);
  }
  EXPECT_NEAR(half.gripper, 0.5, kTol);
  EXPECT_NEAR(dut.At(0, 25).gripper, 0.25, kTol);
}

// ACT's PickAndTransferPolicy: the right arm picks the cube where it lies, hands it over at the
// meet point (0, 0.5, 0.25) to the left arm, which closes on it.
TEST_F(ScriptedPolicyTest, TransferCubePicksAtTheCubeAndHandsOverAtTheMeetPoint) {
  const ScriptedTrajectory dut(TaskId::kTransferCube, {box_}, left_, right_);
  ExpectPosition(dut.At(1, 90), {box_[0], box_[1], box_[2] + 0.08}, "above the cube");
  EXPECT_EQ(dut.At(1, 90).gripper, 1);
  ExpectPosition(dut.At(1, 130), {box_[0], box_[1], box_[2] - 0.015}, "down at the cube");
  EXPECT_EQ(dut.At(1, 170).gripper, 0) << "closed on the cube";
  ExpectPosition(dut.At(1, 220), {0, 0.5, 0.25}, "right arm at the meet point");
  ExpectPosition(dut.At(0, 260), {0.02, 0.5, 0.23}, "left arm at the meet point");
  EXPECT_EQ(dut.At(0, 310).gripper, 0) << "the left gripper has closed";
  EXPECT_EQ(dut.At(1, 310).gripper, 1) << "the right one has let go";
  // The pick orientation: the right arm's start turned -60 degrees about y.
  const EeTarget pick = dut.At(1, 90);
  EXPECT_NEAR(pick.quaternion[0], std::cos(M_PI / 6), kTol);
  EXPECT_NEAR(pick.quaternion[1], 0, kTol);
  EXPECT_NEAR(pick.quaternion[2], -std::sin(M_PI / 6), kTol);
  EXPECT_NEAR(pick.quaternion[3], 0, kTol);
  // Where the cube lies moves the pick, not the hand-over.
  ObjectPose moved = box_;
  moved[0] += 0.05;
  const ScriptedTrajectory other(TaskId::kTransferCube, {moved}, left_, right_);
  EXPECT_NEAR(other.At(1, 90).position[0], box_[0] + 0.05, kTol);
  EXPECT_EQ(other.At(1, 220).position, dut.At(1, 220).position);
}

// ACT's InsertionPolicy: the left arm takes the socket, the right the peg, and they meet
// around (0, 0.5, 0.15), the peg lifted to the socket's opening.
TEST_F(ScriptedPolicyTest, InsertionTakesSocketAndPegToTheMeetPoint) {
  const ScriptedTrajectory dut(TaskId::kInsertion, {peg_, socket_}, left_, right_);
  ExpectPosition(dut.At(0, 120), {socket_[0], socket_[1], socket_[2] + 0.08}, "above the socket");
  ExpectPosition(dut.At(1, 120), {peg_[0], peg_[1], peg_[2] + 0.08}, "above the peg");
  ExpectPosition(dut.At(0, 170), {socket_[0], socket_[1], socket_[2] - 0.03}, "at the socket");
  EXPECT_EQ(dut.At(0, 220).gripper, 0);
  EXPECT_EQ(dut.At(1, 220).gripper, 0);
  const EeTarget left_end = dut.At(0, 400), right_end = dut.At(1, 400);
  ExpectPosition(left_end, {-0.05, 0.5, 0.15}, "socket at the meet point");
  EXPECT_NEAR(right_end.position[0], 0.05, kTol);
  EXPECT_NEAR(right_end.position[1], 0.5, kTol);
  EXPECT_GT(right_end.position[2], 0.15) << "the peg is lifted to the socket's opening";
  EXPECT_LT(right_end.position[2], 0.15 + 0.03);
}

TEST_F(ScriptedPolicyTest, MissingTaskObjectsAreAnErrorNotAGuess) {
  EXPECT_THROW(ScriptedTrajectory(TaskId::kTransferCube, {}, left_, right_), std::out_of_range);
  EXPECT_THROW(ScriptedTrajectory(TaskId::kInsertion, {peg_}, left_, right_), std::out_of_range);
}

}  // namespace
}  // namespace msact::sim
