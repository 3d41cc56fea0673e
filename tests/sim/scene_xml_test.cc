#include "services/sim/scene_xml.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "services/sim/aloha_sim.h"

namespace msact::sim {
namespace {

int Id(const mjModel* m, mjtObj type, const std::string& name) {
  return mj_name2id(m, type, name.c_str());
}

// MuJoCo's contact filter: two geoms collide when either's contype meets the other's
// conaffinity.
bool MayCollide(const mjModel* m, const std::string& a, const std::string& b) {
  const int ga = Id(m, mjOBJ_GEOM, a), gb = Id(m, mjOBJ_GEOM, b);
  EXPECT_GE(ga, 0) << a;
  EXPECT_GE(gb, 0) << b;
  if (ga < 0 || gb < 0) return false;
  return (m->geom_contype[ga] & m->geom_conaffinity[gb]) != 0 ||
         (m->geom_contype[gb] & m->geom_conaffinity[ga]) != 0;
}

TEST(SceneXmlTest, TaskNamesParseInBothSpellingsAndAnUnknownOneIsAClearError) {
  EXPECT_EQ(ParseTaskId("transfer_cube"), TaskId::kTransferCube);
  EXPECT_EQ(ParseTaskId("sim_transfer_cube"), TaskId::kTransferCube);
  EXPECT_EQ(ParseTaskId("insertion"), TaskId::kInsertion);
  EXPECT_EQ(ParseTaskId("sim_insertion"), TaskId::kInsertion);
  for (const TaskId task : {TaskId::kTransferCube, TaskId::kInsertion}) {
    EXPECT_EQ(ParseTaskId(TaskName(task)), task);
  }
  try {
    ParseTaskId("Insertion");
    FAIL() << "task names are case-sensitive";
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "unknown task 'Insertion' (transfer_cube or insertion)");
  }
}

// The joint-position scene has ACT's 16 position actuators in ACT's order (per arm the six
// joints, then the two fingers), which is what the 14-joint commands are mapped onto.
TEST(SceneXmlTest, TheJointSceneHasActsSixteenActuatorsInActsOrder) {
  const MjModelPtr model =
      LoadModelXml(AlohaSceneXml(TaskId::kTransferCube, ArmDrive::kJointPosition));
  const mjModel* m = model.get();
  ASSERT_EQ(m->nu, 16);
  EXPECT_EQ(m->nmocap, 0);
  EXPECT_EQ(m->neq, 0);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.002);
  int a = 0;
  for (const char* side : {"left", "right"}) {
    for (const char* joint : {"waist", "shoulder", "elbow", "forearm_roll", "wrist_angle",
                              "wrist_rotate", "left_finger", "right_finger"}) {
      const std::string name = std::string("vx300s_") + side + "/" + joint;
      EXPECT_EQ(m->actuator_trnid[2 * a], Id(m, mjOBJ_JOINT, name)) << "actuator " << a;
      ++a;
    }
  }
  const int waist = 0, shoulder = 1;
  EXPECT_DOUBLE_EQ(m->actuator_gainprm[waist * mjNGAIN], 800);
  EXPECT_DOUBLE_EQ(m->actuator_forcerange[2 * waist + 1], 150);
  EXPECT_DOUBLE_EQ(m->actuator_gainprm[shoulder * mjNGAIN], 1600);
  EXPECT_DOUBLE_EQ(m->actuator_forcerange[2 * shoulder + 1], 300);
}

// The scripted demonstrations' scene: the arms follow two mocap bodies through welds, and only
// the fingers have actuators.
TEST(SceneXmlTest, TheMocapSceneWeldsEachGripperToAMocapBody) {
  const MjModelPtr model = LoadModelXml(AlohaSceneXml(TaskId::kInsertion, ArmDrive::kMocapWeld));
  const mjModel* m = model.get();
  EXPECT_EQ(m->nmocap, 2);
  ASSERT_EQ(m->neq, 2);
  ASSERT_EQ(m->nu, 4);
  for (int a = 0; a < m->nu; ++a) {
    const std::string joint = mj_id2name(m, mjOBJ_JOINT, m->actuator_trnid[2 * a]);
    EXPECT_NE(joint.find("_finger"), std::string::npos) << joint;
  }
  for (int e = 0; e < 2; ++e) {
    EXPECT_EQ(m->eq_type[e], mjEQ_WELD);
    const std::string side = e == 0 ? "left" : "right";
    EXPECT_EQ(m->eq_obj1id[e], Id(m, mjOBJ_BODY, "mocap_" + side));
    EXPECT_EQ(m->eq_obj2id[e], Id(m, mjOBJ_BODY, "vx300s_" + side + "/gripper_link"));
  }
}

TEST(SceneXmlTest, EachTaskHasItsOwnObjectsAndEverySceneTheRigsCameras) {
  const MjModelPtr transfer =
      LoadModelXml(AlohaSceneXml(TaskId::kTransferCube, ArmDrive::kJointPosition));
  const MjModelPtr insertion =
      LoadModelXml(AlohaSceneXml(TaskId::kInsertion, ArmDrive::kJointPosition));
  EXPECT_GE(Id(transfer.get(), mjOBJ_GEOM, "red_box"), 0);
  EXPECT_EQ(Id(transfer.get(), mjOBJ_GEOM, "red_peg"), -1);
  EXPECT_EQ(transfer->njnt, 16 + 1) << "arm joints and the box's free joint";
  for (const char* geom : {"red_peg", "socket-1", "socket-2", "socket-3", "socket-4", "pin"}) {
    EXPECT_GE(Id(insertion.get(), mjOBJ_GEOM, geom), 0) << geom;
  }
  EXPECT_EQ(Id(insertion.get(), mjOBJ_GEOM, "red_box"), -1);
  EXPECT_EQ(insertion->njnt, 16 + 2);
  for (const mjModel* m : {transfer.get(), insertion.get()}) {
    for (const char* camera : {"top", "front", "left_wrist", "right_wrist"}) {
      EXPECT_GE(Id(m, mjOBJ_CAMERA, camera), 0) << camera;
    }
  }
}

// Each arm collides with the table and the task objects but with neither itself nor the other
// arm (the primitive links are bulkier than the original meshes).
TEST(SceneXmlTest, ArmsCollideWithTableAndObjectsButNotWithEachOther) {
  const MjModelPtr model =
      LoadModelXml(AlohaSceneXml(TaskId::kInsertion, ArmDrive::kJointPosition));
  const mjModel* m = model.get();
  const std::string left = "vx300s_left/10_left_gripper_finger";
  const std::string right = "vx300s_right/10_left_gripper_finger";
  EXPECT_FALSE(MayCollide(m, left, right));
  EXPECT_FALSE(MayCollide(m, left, "vx300s_left/10_right_gripper_finger"));
  EXPECT_FALSE(MayCollide(m, "vx300s_left/3_upper_arm", "vx300s_right/3_upper_arm"));
  for (const std::string& finger : {left, right}) {
    EXPECT_TRUE(MayCollide(m, finger, "table")) << finger;
    EXPECT_TRUE(MayCollide(m, finger, "red_peg")) << finger;
    EXPECT_TRUE(MayCollide(m, finger, "socket-1")) << finger;
  }
  EXPECT_TRUE(MayCollide(m, "red_peg", "pin")) << "the peg meets the socket's pin";
  EXPECT_TRUE(MayCollide(m, "red_peg", "table"));
}

TEST(SceneXmlTest, ExtraWorldbodyXmlIsAddedToTheScene) {
  const std::string extra =
      R"(<body name="disturbance" pos="0.1 0.6 0.3"><geom name="distractor" type="sphere" size="0.02"/></body>)";
  const MjModelPtr with =
      LoadModelXml(AlohaSceneXml(TaskId::kTransferCube, ArmDrive::kJointPosition, extra));
  const MjModelPtr without =
      LoadModelXml(AlohaSceneXml(TaskId::kTransferCube, ArmDrive::kJointPosition));
  const int body = Id(with.get(), mjOBJ_BODY, "disturbance");
  ASSERT_GE(body, 0);
  EXPECT_EQ(with->body_parentid[body], 0) << "a child of the world";
  EXPECT_GE(Id(with.get(), mjOBJ_GEOM, "distractor"), 0);
  EXPECT_EQ(with->ngeom, without->ngeom + 1);
  EXPECT_EQ(Id(without.get(), mjOBJ_BODY, "disturbance"), -1);
  EXPECT_THROW(LoadModelXml(AlohaSceneXml(TaskId::kTransferCube, ArmDrive::kJointPosition,
                                          "<body><unknown_element/></body>")),
               SceneError);
}

}  // namespace
}  // namespace msact::sim
