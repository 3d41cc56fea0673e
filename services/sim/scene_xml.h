#pragma once

#include <string>

namespace msact::sim {

/// The two ACT simulation tasks.
enum class TaskId { kTransferCube, kInsertion };

/// How the arms are driven in a generated scene.
enum class ArmDrive {
  kJointPosition,  ///< position actuators on every joint (the policy / replay scene)
  kMocapWeld,      ///< arms follow mocap bodies welded to the grippers (scripted demonstrations)
};

/// The project's own MJCF of the bimanual ALOHA table, built from primitive geoms.
///
/// Kinematics (link offsets, joint axes and ranges), inertias, joint friction, actuator gains,
/// finger ranges, camera poses and task objects follow the original ACT scene; link shapes are
/// capsules and boxes sized to the original meshes. Geom, joint and camera names are the
/// original ones where the task logic needs them (`red_box`, `table`,
/// `vx300s_left/10_left_gripper_finger`, ...), plus the rig's camera names `top`, `front`,
/// `left_wrist`, `right_wrist`. Physics at 2 ms. `extra_worldbody_xml` is appended to the
/// worldbody (a visual disturbance's bodies).
std::string AlohaSceneXml(TaskId task, ArmDrive drive, const std::string& extra_worldbody_xml = "");

/// "transfer_cube" / "insertion". @throws std::invalid_argument for an unknown name.
TaskId ParseTaskId(const std::string& name);
const char* TaskName(TaskId task);

}  // namespace msact::sim
