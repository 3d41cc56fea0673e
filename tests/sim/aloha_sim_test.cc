#include "services/sim/aloha_sim.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace msact::sim {
namespace {

// ACT's own scene files (reference data, not part of the project): $MSACT_ALOHA_REFERENCE_DIR,
// else ../shared beside the source tree. CI sets MSACT_REQUIRE_ALOHA_REFERENCE so that their
// absence fails there instead of skipping.
const std::string kReference = [] {
  const char* dir = std::getenv("MSACT_ALOHA_REFERENCE_DIR");
  return std::string(dir != nullptr && *dir != '\0' ? dir : MSACT_ALOHA_REFERENCE_DIR);
}();

void ExpectAlohaLayout(const mjModel* m, int objects, int expected_ncam_at_least) {
  for (const char* side : {"left", "right"}) {
    for (const char* joint : {"waist", "shoulder", "elbow", "forearm_roll", "wrist_angle",
                              "wrist_rotate", "left_finger", "right_finger"}) {
      const std::string name = std::string("vx300s_") + side + "/" + joint;
      EXPECT_GE(mj_name2id(m, mjOBJ_JOINT, name.c_str()), 0) << name;
    }
    EXPECT_GE(mj_name2id(m, mjOBJ_CAMERA, (std::string(side) + "_wrist").c_str()), 0);
  }
  EXPECT_EQ(m->nu, 16);
  EXPECT_EQ(m->njnt, 16 + objects);
  EXPECT_GE(m->ncam, expected_ncam_at_least);
  EXPECT_GE(mj_name2id(m, mjOBJ_CAMERA, "top"), 0);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.002);
}

TEST(AlohaSimTest, OwnScenesHaveTheAlohaLayout) {
  const RobotConfig robot = RobotConfig::OriginalAloha();
  AlohaSim transfer({}, TaskId::kTransferCube, robot);
  ExpectAlohaLayout(transfer.model(), 1, 4);
  EXPECT_GE(transfer.CameraId("front"), 0);
  AlohaSim insertion({}, TaskId::kInsertion, robot);
  ExpectAlohaLayout(insertion.model(), 2, 4);
  for (const char* geom : {"socket-1", "socket-4", "pin", "red_peg", "table"}) {
    EXPECT_GE(mj_name2id(insertion.model(), mjOBJ_GEOM, geom), 0) << geom;
  }
  // The mocap scene drives only the fingers.
  AlohaSim mocap({"", ArmDrive::kMocapWeld}, TaskId::kTransferCube, robot);
  EXPECT_EQ(mocap.model()->nu, 4);
  EXPECT_EQ(mocap.model()->nmocap, 2);
}

// arm_state_t says grippers' effort is in mA: the sim reports the servo current for the finger
// actuator's force, not the force.
TEST(AlohaSimTest, GripperEffortIsTheServoCurrentOfTheFingerForce) {
  const RobotConfig robot = RobotConfig::OriginalAloha();
  AlohaSim sim({}, TaskId::kTransferCube, robot);
  std::array<double, aloha::kNumJoints> command{};
  const RigState start = sim.State();
  std::copy(start.position.begin(), start.position.end(), command.begin());
  command[static_cast<int>(aloha::ArmJoint::kGripper)] = 0.0;  // close the left gripper
  for (int tick = 0; tick < 5; ++tick) {
    sim.SetCommand(command.data());
    sim.Step();
  }
  const RigState state = sim.State();
  const mjModel* m = sim.model();
  const int finger_joint = mj_name2id(m, mjOBJ_JOINT, "vx300s_left/left_finger");
  ASSERT_GE(finger_joint, 0);
  int left_finger = -1;
  for (int a = 0; a < m->nu; ++a) {
    if (m->actuator_trnid[2 * a] == finger_joint) left_finger = a;
  }
  ASSERT_GE(left_finger, 0);
  const double force_n = sim.data()->actuator_force[left_finger];
  EXPECT_GT(std::abs(force_n), 1e-3) << "the closing finger pushes";
  EXPECT_NEAR(state.effort[static_cast<int>(aloha::ArmJoint::kGripper)],
              robot.FollowerGripperCurrentMa(force_n), 1e-9);
}

TEST(AlohaSimTest, OriginalActScenesLoadUnchanged) {
  if (!std::filesystem::exists(kReference)) {
    const char* required = std::getenv("MSACT_REQUIRE_ALOHA_REFERENCE");
    if (required != nullptr && *required != '\0')
      FAIL() << "no ACT reference scene at " << kReference;
    GTEST_SKIP() << "no " << kReference;
  }
  const RobotConfig robot = RobotConfig::OriginalAloha();
  AlohaSim transfer({kReference + "/bimanual_viperx_transfer_cube.xml"}, TaskId::kTransferCube,
                    robot);
  ExpectAlohaLayout(transfer.model(), 1, 7);
  EXPECT_GE(transfer.CameraId("front"), 0);  // mapped to ACT's "angle" camera
  AlohaSim insertion({kReference + "/bimanual_viperx_insertion.xml"}, TaskId::kInsertion, robot);
  ExpectAlohaLayout(insertion.model(), 2, 7);
}

TEST(AlohaSimTest, StartsInActStartPoseWithNormalisedGrippers) {
  AlohaSim dut({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  dut.Reset(3);
  const RigState state = dut.State();
  EXPECT_DOUBLE_EQ(state.position[1], -0.96);  // left shoulder
  EXPECT_DOUBLE_EQ(state.position[9], 1.16);   // right elbow
  // ACT's start fingers (0.02239 m) normalised with the original calibration.
  EXPECT_NEAR(state.position[6], (0.02239 - 0.01844) / (0.058 - 0.01844), 1e-9);
  EXPECT_EQ(dut.ObjectPoses()[0], SampleObjectPoses(TaskId::kTransferCube, 3)[0]);
}

TEST(AlohaSimTest, CommandsMoveJointsAndGrippers) {
  AlohaSim dut({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  dut.Reset(0);
  std::array<double, aloha::kNumJoints> command = dut.State().position;
  command[0] = 0.3;   // left waist
  command[13] = 1.0;  // right gripper fully open
  dut.SetCommand(command.data());
  for (int t = 0; t < 50; ++t) dut.Step();
  const RigState state = dut.State();
  EXPECT_NEAR(state.position[0], 0.3, 0.05);
  EXPECT_GT(state.position[13], 0.9);
  EXPECT_EQ(dut.tick(), 50);
}

TEST(AlohaSimTest, BoxRestingOnTheTableIsStageZero) {
  AlohaSim dut({}, TaskId::kTransferCube, RobotConfig::OriginalAloha());
  dut.Reset(0);
  for (int t = 0; t < 25; ++t) dut.Step();
  EXPECT_TRUE(dut.Contacts().Has("red_box", "table"));
  EXPECT_EQ(dut.reward_stage(), 0);
}

TEST(AlohaSimTest, BadScenesGiveClearErrors) {
  EXPECT_THROW(AlohaSim({"/nonexistent.xml"}, TaskId::kTransferCube, RobotConfig::OriginalAloha()),
               SceneError);
  EXPECT_THROW(LoadModelXml("<mujoco><worldbody><body><geom size='0.1'/></body></worldbody>"),
               SceneError);
}

}  // namespace
}  // namespace msact::sim
