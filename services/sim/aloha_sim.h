#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "services/common/robot_spec.h"
#include "services/sim/scene_xml.h"
#include "services/sim/task_rules.h"
#include "services/sim/visual_disturbance.h"

namespace msact::sim {

/// Thrown when a scene cannot be loaded or lacks what the ALOHA layout needs.
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where a scene comes from: the project's generated MJCF, or an MJCF file on disk (e.g. the
/// original ACT scene, run unchanged).
struct SceneSource {
  std::string file;  ///< empty: generate AlohaSceneXml(task, drive)
  ArmDrive drive = ArmDrive::kJointPosition;
  /// What the cameras see besides the task (distractors and the occluder: built-in scene only).
  Disturbance disturbance = Disturbance::kNone;
};

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

/// Loads MJCF from a file, or from text through MuJoCo's virtual file system.
/// @throws SceneError with MuJoCo's message.
MjModelPtr LoadModelFile(const std::string& path);
MjModelPtr LoadModelXml(const std::string& xml);

/// The state of the whole simulated rig, both arms, in ACT's 14-joint layout (one arm of the real
/// rig is arm_bridge::ArmState): arm joints [rad], [rad/s], actuator force [N m];
/// grippers normalised finger position 0 (closed) .. 1 (open), its rate [1/s], and the current
/// [mA] the real gripper servo would draw for the finger actuator's force, as arm_state_t says
/// (RobotConfig::FollowerGripperCurrentMa).
struct RigState {
  std::array<double, aloha::kNumJoints> position{};
  std::array<double, aloha::kNumJoints> velocity{};
  std::array<double, aloha::kNumJoints> effort{};
};

/// The simulated ALOHA rig running one task: a MuJoCo model and its data, the mapping between
/// MuJoCo's joints/actuators and the 14-joint ACT vector, and the task's reward rules.
///
/// One tick is 20 ms: SetCommand() then Step() runs 10 physics steps of 2 ms. Works with the
/// project's scene and with the original ACT files (same joint, geom and actuator layout); in a
/// kMocapWeld scene the arms follow SetMocapPose() and only the grippers take commands.
/// Not thread-safe.
class AlohaSim {
 public:
  static constexpr int kPhysicsStepsPerTick = 10;

  /// @throws SceneError when the scene lacks a joint, actuator or object the task needs.
  AlohaSim(const SceneSource& source, TaskId task, const RobotConfig& robot);

  /// Start pose (ACT's START_ARM_POSE), grippers at the start pose's opening, objects from
  /// SampleObjectPoses(task, seed), the visual disturbance drawn from the seed, time and tick
  /// reset to 0.
  void Reset(uint64_t seed);
  /// Sets the targets for the next ticks: 14 values in ACT's layout (arm joints [rad],
  /// grippers normalised). Clamped to the actuators' ranges by MuJoCo.
  void SetCommand(const double* position);
  /// Sets a mocap target: position [m] and quaternion (w, x, y, z), index 0 left, 1 right.
  void SetMocapPose(int arm, const double* position, const double* quaternion);
  /// The mocap pose that holds the arm where it is now (for starting a scripted trajectory).
  void CurrentMocapPose(int arm, double* position, double* quaternion) const;
  /// Advances one 50 Hz tick and updates the reward stage.
  void Step();

  Disturbance disturbance() const { return disturbance_.disturbance(); }

  RigState State() const;
  int reward_stage() const { return reward_stage_; }
  int max_reward_stage() const { return max_reward_stage_; }
  int64_t tick() const { return tick_; }
  TaskId task() const { return task_; }
  uint64_t seed() const { return seed_; }
  ContactSet Contacts() const;
  std::vector<ObjectPose> ObjectPoses() const;
  /// Moves the task objects (tests: constructed situations, and "an object moves").
  void SetObjectPoses(const std::vector<ObjectPose>& poses);

  /// Camera id for a rig camera name; "front" falls back to the original scene's "angle".
  /// Returns -1 when the scene has no such camera.
  int CameraId(const std::string& name) const;

  const mjModel* model() const { return model_.get(); }
  mjData* data() { return data_.get(); }
  const mjData* data() const { return data_.get(); }
  const RobotConfig& robot() const { return robot_; }

 private:
  struct ArmIndex {
    std::array<int, 6> joint_qpos{}, joint_dof{}, joint_actuator{};
    int finger_qpos = -1, finger_dof = -1;           // the "left_finger" slide of the arm
    int finger_actuator = -1, mirror_actuator = -1;  // left and right finger actuators
    int mocap = -1;
    std::array<double, 3> weld_pos{};  // gripper pose relative to the mocap body at qpos0
    std::array<double, 4> weld_quat{};
    int gripper_body = -1;
  };

  void ApplyStartPose();
  void UpdateReward();

  MjModelPtr model_;
  MjDataPtr data_;
  VisualDisturbance disturbance_;
  TaskId task_;
  RobotConfig robot_;
  std::array<ArmIndex, 2> arms_;
  std::vector<int> object_qpos_;
  std::vector<std::string> geom_names_;
  int reward_stage_ = 0;
  int max_reward_stage_ = 0;
  int64_t tick_ = 0;
  uint64_t seed_ = 0;
};

}  // namespace msact::sim
