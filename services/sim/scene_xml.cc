#include "services/sim/scene_xml.h"

#include <sstream>
#include <stdexcept>

namespace msact::sim {
namespace {

// One ViperX 300 6DOF arm. Body offsets, joint ranges, inertials and frictionloss are the
// original model's; the meshes are replaced by primitives of the same extent. The right arm is
// the same chain rotated by pi about z, with its finger names mirrored as in the original.
std::string ArmXml(const std::string& side) {
  const std::string p = "vx300s_" + side;
  const bool right = side == "right";
  std::ostringstream x;
  x << R"(<body name=")" << p << R"(" childclass=")" << side << R"(_arm" pos=")"
    << (right ? "0.469" : "-0.469") << R"( 0.5 0")" << (right ? R"( euler="0 0 3.1416")" : "")
    << R"(>
  <geom name=")"
    << p
    << R"(/1_base" type="box" pos="0 0.02 0.039" size="0.1 0.1 0.039" contype="0" conaffinity="0" material="arm_dark"/>
  <body name=")"
    << p << R"(/shoulder_link" pos="0 0 0.079">
    <inertial pos="0.000259233 -3.3552e-06 0.0116129" quat="-0.476119 0.476083 0.52279 0.522826" mass="0.798614" diaginertia="0.00120156 0.00113744 0.0009388"/>
    <joint name=")"
    << p << R"(/waist" axis="0 0 1" limited="true" range="-3.14158 3.14158" frictionloss="50"/>
    <geom name=")"
    << p << R"(/2_shoulder" type="cylinder" pos="0 0 0.029" size="0.06 0.032" material="arm_dark"/>
    <body name=")"
    << p << R"(/upper_arm_link" pos="0 0 0.04805">
      <inertial pos="0.0206949 4e-10 0.226459" quat="0 0.0728458 0 0.997343" mass="0.792592" diaginertia="0.00911338 0.008925 0.000759317"/>
      <joint name=")"
    << p << R"(/shoulder" axis="0 1 0" limited="true" range="-1.85005 1.25664" frictionloss="60"/>
      <geom name=")"
    << p
    << R"(/3_upper_arm" type="capsule" fromto="0 0 0.02 0.05955 0 0.3" size="0.03" material="arm"/>
      <body name=")"
    << p << R"(/upper_forearm_link" pos="0.05955 0 0.3">
        <inertial pos="0.105723 0 0" quat="-0.000621631 0.704724 0.0105292 0.709403" mass="0.322228" diaginertia="0.00144107 0.00134228 0.000152047"/>
        <joint name=")"
    << p << R"(/elbow" axis="0 1 0" limited="true" range="-1.76278 1.6057" frictionloss="60"/>
        <geom name=")"
    << p
    << R"(/4_upper_forearm" type="capsule" fromto="0.02 0 0 0.2 0 0" size="0.022" material="arm"/>
        <body name=")"
    << p << R"(/lower_forearm_link" pos="0.2 0 0">
          <inertial pos="0.0513477 0.00680462 0" quat="-0.702604 -0.0796724 -0.702604 0.0796724" mass="0.414823" diaginertia="0.0005911 0.000546493 0.000155707"/>
          <joint name=")"
    << p
    << R"(/forearm_roll" axis="1 0 0" limited="true" range="-3.14158 3.14158" frictionloss="30"/>
          <geom name=")"
    << p
    << R"(/5_lower_forearm" type="capsule" fromto="0.01 0 0 0.095 0 0" size="0.024" material="arm_dark"/>
          <body name=")"
    << p << R"(/wrist_link" pos="0.1 0 0">
            <inertial pos="0.046743 -7.6652e-06 0.010565" quat="-0.00100191 0.544586 0.0026583 0.8387" mass="0.115395" diaginertia="5.45707e-05 4.63101e-05 4.32692e-05"/>
            <joint name=")"
    << p << R"(/wrist_angle" axis="0 1 0" limited="true" range="-1.8675 2.23402" frictionloss="30"/>
            <geom name=")"
    << p << R"(/6_wrist" type="box" pos="0.03 0 0.007" size="0.03 0.027 0.027" material="arm"/>
            <body name=")"
    << p << R"(/gripper_link" pos="0.069744 0 0">
              <inertial pos="0.0395662 -2.56311e-07 0.00400649" quat="0.62033 0.619916 -0.339682 0.339869" mass="0.251652" diaginertia="0.000689546 0.000650316 0.000468142"/>
              <joint name=")"
    << p
    << R"(/wrist_rotate" axis="1 0 0" limited="true" range="-3.14158 3.14158" frictionloss="30"/>
              <body name=")"
    << p << R"(/camera_focus" pos="0.15 0 0.01"/>
              <camera name=")"
    << side << R"(_wrist" pos="-0.1 0 0.16" fovy="20" mode="targetbody" target=")" << p
    << R"(/camera_focus"/>
              <geom name=")"
    << p
    << R"(/7_gripper" type="box" pos="0.0214 0 0.0076" size="0.0214 0.02 0.0277" material="arm_dark"/>
              <geom name=")"
    << p
    << R"(/9_gripper_bar" type="box" pos="0.0469 0 0" size="0.0296 0.075 0.035" material="arm"/>
              <body name=")"
    << p << R"(/left_finger_link" pos="0.0687 0 0">
                <inertial pos="0.017344 -0.0060692 0" quat="0.449364 0.449364 -0.54596 -0.54596" mass="0.034796" diaginertia="2.48003e-05 1.417e-05 1.20797e-05"/>
                <joint name=")"
    << p
    << R"(/left_finger" axis="0 1 0" type="slide" limited="true" range="0.021 0.057" frictionloss="30"/>
                <geom name=")"
    << p
    << R"(/10_left_gripper_finger" type="box" pos="0.04 -0.0164 0" size="0.045 0.006 0.0305" condim="4" solimp="2 1 0.01" solref="0.01 1" friction="1 0.005 0.0001" material="finger"/>
              </body>
              <body name=")"
    << p << R"(/right_finger_link" pos="0.0687 0 0">
                <inertial pos="0.017344 0.0060692 0" quat="0.44937 -0.44937 0.545955 -0.545955" mass="0.034796" diaginertia="2.48002e-05 1.417e-05 1.20798e-05"/>
                <joint name=")"
    << p
    << R"(/right_finger" axis="0 1 0" type="slide" limited="true" range="-0.057 -0.021" frictionloss="30"/>
                <geom name=")"
    << p
    << R"(/10_right_gripper_finger" type="box" pos="0.04 0.0164 0" size="0.045 0.006 0.0305" condim="4" solimp="2 1 0.01" solref="0.01 1" friction="1 0.005 0.0001" material="finger"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </body>
</body>
)";
  return x.str();
}

// Position actuators with the original gains and force limits, in the 16-actuator order of
// the original (per arm: 6 joints, then the two fingers).
std::string ArmActuatorsXml(const std::string& side, bool with_arm_joints) {
  const std::string p = "vx300s_" + side;
  std::ostringstream x;
  if (with_arm_joints) {
    x << R"(<position joint=")" << p
      << R"(/waist" ctrllimited="true" ctrlrange="-3.14158 3.14158" kp="800" forcelimited="true" forcerange="-150 150"/>
<position joint=")"
      << p
      << R"(/shoulder" ctrllimited="true" ctrlrange="-1.85005 1.25664" kp="1600" forcelimited="true" forcerange="-300 300"/>
<position joint=")"
      << p
      << R"(/elbow" ctrllimited="true" ctrlrange="-1.76278 1.6057" kp="800" forcelimited="true" forcerange="-100 100"/>
<position joint=")"
      << p
      << R"(/forearm_roll" ctrllimited="true" ctrlrange="-3.14158 3.14158" kp="10" forcelimited="true" forcerange="-100 100"/>
<position joint=")"
      << p << R"(/wrist_angle" ctrllimited="true" ctrlrange="-1.8675 2.23402" kp="50"/>
<position joint=")"
      << p << R"(/wrist_rotate" ctrllimited="true" ctrlrange="-3.14158 3.14158" kp="20"/>
)";
  }
  x << R"(<position joint=")" << p
    << R"(/left_finger" ctrllimited="true" ctrlrange="0.021 0.057" kp="200"/>
<position joint=")"
    << p << R"(/right_finger" ctrllimited="true" ctrlrange="-0.057 -0.021" kp="200"/>
)";
  return x.str();
}

// Objects collide with everything (conaffinity covers both arms' contype bits).
const char* kObjectContact = R"(conaffinity="7" condim="4" solimp="2 1 0.01" solref="0.01 1")";

std::string TaskObjectsXml(TaskId task) {
  std::ostringstream x;
  if (task == TaskId::kTransferCube) {
    x << R"(<body name="box" pos="0.2 0.5 0.05">
  <joint name="red_box_joint" type="free" frictionloss="0.01"/>
  <inertial pos="0 0 0" mass="0.05" diaginertia="0.002 0.002 0.002"/>
  <geom name="red_box" type="box" size="0.02 0.02 0.02" )"
      << kObjectContact << R"( friction="1 0.005 0.0001" rgba="1 0 0 1"/>
</body>
)";
  } else {
    x << R"(<body name="peg" pos="0.2 0.5 0.05">
  <joint name="red_peg_joint" type="free" frictionloss="0.01"/>
  <inertial pos="0 0 0" mass="0.05" diaginertia="0.002 0.002 0.002"/>
  <geom name="red_peg" type="box" size="0.06 0.01 0.01" )"
      << kObjectContact << R"( friction="1 0.005 0.0001" rgba="1 0 0 1"/>
</body>
<body name="socket" pos="-0.2 0.5 0.05">
  <joint name="blue_socket_joint" type="free" frictionloss="0.01"/>
  <inertial pos="0 0 0" mass="0.05" diaginertia="0.002 0.002 0.002"/>
  <geom name="socket-1" type="box" pos="0 0 -0.02" size="0.06 0.018 0.002" )"
      << kObjectContact << R"( friction="1 0.05 0.001" rgba="0 0 1 1"/>
  <geom name="socket-2" type="box" pos="0 0 0.02" size="0.06 0.018 0.002" )"
      << kObjectContact << R"( friction="1 0.05 0.001" rgba="0 0 1 1"/>
  <geom name="socket-3" type="box" pos="0 0.02 0" size="0.06 0.002 0.018" )"
      << kObjectContact << R"( friction="1 0.05 0.001" rgba="0 0 1 1"/>
  <geom name="socket-4" type="box" pos="0 -0.02 0" size="0.06 0.002 0.018" )"
      << kObjectContact << R"( friction="1 0.05 0.001" rgba="0 0 1 1"/>
  <geom name="pin" type="box" size="0.04 0.01 0.01" )"
      << kObjectContact << R"( friction="1 0.005 0.0001" rgba="1 0 0 1"/>
</body>
)";
  }
  return x.str();
}

}  // namespace

TaskId ParseTaskId(const std::string& name) {
  if (name == "transfer_cube" || name == "sim_transfer_cube") return TaskId::kTransferCube;
  if (name == "insertion" || name == "sim_insertion") return TaskId::kInsertion;
  throw std::invalid_argument("unknown task '" + name + "' (transfer_cube or insertion)");
}

const char* TaskName(TaskId task) {
  return task == TaskId::kTransferCube ? "transfer_cube" : "insertion";
}

std::string AlohaSceneXml(TaskId task, ArmDrive drive, const std::string& extra_worldbody_xml) {
  const bool mocap = drive == ArmDrive::kMocapWeld;
  std::ostringstream x;
  x << R"(<mujoco model="msact_aloha_)" << TaskName(task) << R"(">
<compiler angle="radian" inertiafromgeom="auto" inertiagrouprange="4 5"/>
<option timestep="0.002"/>
<visual>
  <map fogstart="1.5" fogend="5" force="0.1" znear="0.1"/>
  <quality shadowsize="2048" offsamples="4"/>
  <headlight ambient="0.4 0.4 0.4"/>
  <global offwidth="1280" offheight="960"/>
</visual>
<default>
  <!-- Each arm collides with the table and the task objects, but not with itself or the other
       arm: the primitive links are bulkier than the original meshes, and where the grippers
       meet for a hand-over the boxes would jam where the thin original fingers pass. -->
  <default class="left_arm"><geom contype="2" conaffinity="1"/></default>
  <default class="right_arm"><geom contype="4" conaffinity="1"/></default>
</default>
<asset>
  <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.6 0.65" rgb2="0.15 0.15 0.2" width="64" height="64"/>
  <material name="arm" rgba="0.15 0.15 0.15 1"/>
  <material name="arm_dark" rgba="0.08 0.08 0.08 1"/>
  <material name="finger" rgba="0.3 0.3 0.3 1"/>
</asset>
<worldbody>
  <light castshadow="false" directional="true" diffuse=".3 .3 .3" specular="0.3 0.3 0.3" pos="-1 -1 1" dir="1 1 -1"/>
  <light castshadow="false" directional="true" diffuse=".3 .3 .3" specular="0.3 0.3 0.3" pos="1 -1 1" dir="-1 1 -1"/>
  <light castshadow="false" directional="true" diffuse=".3 .3 .3" specular="0.3 0.3 0.3" pos="0 1 1" dir="0 -1 -1"/>
  <body name="table" pos="0 .6 0">
    <geom name="table" type="box" pos="0 0 -0.015" size="0.6096 0.381 0.015" conaffinity="7" rgba="0.2 0.2 0.2 1"/>
  </body>
  <body name="midair" pos="0 .6 0.2"/>
  <camera name="top" pos="0 0.6 0.8" fovy="78" mode="targetbody" target="table"/>
  <camera name="front" pos="0 0 0.6" fovy="78" mode="targetbody" target="table"/>
)";
  x << ArmXml("left") << ArmXml("right");
  if (mocap) {
    // Placed where ACT places them: at qpos0 each mocap body sits 0.1347 m ahead of its
    // gripper_link, so the welds' reference poses (and hence ACT's waypoint conventions) match.
    x << R"(<body mocap="true" name="mocap_left" pos="0.095 0.50 0.425"/>
<body mocap="true" name="mocap_right" pos="-0.095 0.50 0.425"/>
)";
  }
  x << TaskObjectsXml(task) << extra_worldbody_xml << "</worldbody>\n";
  if (mocap) {
    x << R"(<equality>
  <weld body1="mocap_left" body2="vx300s_left/gripper_link" solref="0.01 1" solimp=".25 .25 0.001"/>
  <weld body1="mocap_right" body2="vx300s_right/gripper_link" solref="0.01 1" solimp=".25 .25 0.001"/>
</equality>
)";
  }
  x << "<actuator>\n"
    << ArmActuatorsXml("left", !mocap) << ArmActuatorsXml("right", !mocap) << "</actuator>\n";
  x << "</mujoco>\n";
  return x.str();
}

}  // namespace msact::sim
