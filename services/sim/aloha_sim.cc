#include "services/sim/aloha_sim.h"

#include <algorithm>
#include <cstring>

namespace msact::sim {
namespace {

constexpr const char* kArmJoints[6] = {"waist",        "shoulder",    "elbow",
                                       "forearm_roll", "wrist_angle", "wrist_rotate"};
constexpr const char* kSides[2] = {"left", "right"};
// ACT's START_ARM_POSE finger slide position [m] (nearly closed).
constexpr double kStartFingerPositionM = 0.02239;

int RequireId(const mjModel* m, mjtObj type, const std::string& name, const char* what) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw SceneError("scene has no " + std::string(what) + " named '" + name + "'");
  return id;
}

// The actuator that drives joint `joint_id`, or -1.
int ActuatorForJoint(const mjModel* m, int joint_id) {
  for (int u = 0; u < m->nu; ++u) {
    if (m->actuator_trntype[u] == mjTRN_JOINT && m->actuator_trnid[2 * u] == joint_id) return u;
  }
  return -1;
}

}  // namespace

MjModelPtr LoadModelFile(const std::string& path) {
  char error[1024] = {};
  MjModelPtr model(mj_loadXML(path.c_str(), nullptr, error, sizeof(error)));
  if (!model) throw SceneError(path + ": " + error);
  return model;
}

MjModelPtr LoadModelXml(const std::string& xml) {
  // mjVFS is a few MB: keep it off the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kName = "msact_scene.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(xml.size())) != 0) {
    throw SceneError("cannot create the in-memory scene file");
  }
  const int index = mj_findFileVFS(vfs.get(), kName);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1024] = {};
  MjModelPtr model(mj_loadXML(kName, vfs.get(), error, sizeof(error)));
  mj_deleteVFS(vfs.get());
  if (!model) throw SceneError(std::string("generated scene: ") + error);
  return model;
}

AlohaSim::AlohaSim(const SceneSource& source, TaskId task, const RobotConfig& robot)
    : model_(source.file.empty() ? LoadModelXml(AlohaSceneXml(task, source.drive,
                                                              DisturbanceXml(source.disturbance)))
                                 : LoadModelFile(source.file)),
      data_(mj_makeData(model_.get())),
      disturbance_(source.disturbance, model_.get()),
      task_(task),
      robot_(robot) {
  const mjModel* m = model_.get();
  for (int side = 0; side < 2; ++side) {
    const std::string prefix = std::string("vx300s_") + kSides[side] + "/";
    ArmIndex& arm = arms_[side];
    for (int j = 0; j < 6; ++j) {
      const int joint = RequireId(m, mjOBJ_JOINT, prefix + kArmJoints[j], "joint");
      arm.joint_qpos[j] = m->jnt_qposadr[joint];
      arm.joint_dof[j] = m->jnt_dofadr[joint];
      arm.joint_actuator[j] = ActuatorForJoint(m, joint);
    }
    const int finger = RequireId(m, mjOBJ_JOINT, prefix + "left_finger", "joint");
    const int mirror = RequireId(m, mjOBJ_JOINT, prefix + "right_finger", "joint");
    arm.finger_qpos = m->jnt_qposadr[finger];
    arm.finger_dof = m->jnt_dofadr[finger];
    arm.finger_actuator = ActuatorForJoint(m, finger);
    arm.mirror_actuator = ActuatorForJoint(m, mirror);
    if (arm.finger_actuator < 0 || arm.mirror_actuator < 0) {
      throw SceneError("scene has no actuators on the " + std::string(kSides[side]) + " fingers");
    }
    arm.gripper_body = RequireId(m, mjOBJ_BODY, prefix + "gripper_link", "body");
    const int mocap_body =
        mj_name2id(m, mjOBJ_BODY, (std::string("mocap_") + kSides[side]).c_str());
    arm.mocap = mocap_body >= 0 ? m->body_mocapid[mocap_body] : -1;
    if (source.drive == ArmDrive::kJointPosition) {
      for (int j = 0; j < 6; ++j) {
        if (arm.joint_actuator[j] < 0) {
          throw SceneError("scene has no actuator on " + prefix + kArmJoints[j]);
        }
      }
    } else if (arm.mocap < 0) {
      throw SceneError("mocap scene has no body mocap_" + std::string(kSides[side]));
    }
  }
  for (const auto& name : ObjectJointNames(task)) {
    const int joint = RequireId(m, mjOBJ_JOINT, name, "object joint");
    if (m->jnt_type[joint] != mjJNT_FREE) throw SceneError(name + " is not a free joint");
    object_qpos_.push_back(m->jnt_qposadr[joint]);
  }
  geom_names_.resize(m->ngeom);
  for (int g = 0; g < m->ngeom; ++g) {
    const char* name = mj_id2name(m, mjOBJ_GEOM, g);
    geom_names_[g] = name != nullptr ? name : "";
  }
  // The welds hold each gripper at its qpos0 pose relative to its mocap body.
  mj_resetData(m, data_.get());
  mj_forward(m, data_.get());
  for (ArmIndex& arm : arms_) {
    if (arm.mocap < 0) continue;
    const mjData* d = data_.get();
    double inverse_quat[4];
    mju_negQuat(inverse_quat, d->mocap_quat + 4 * arm.mocap);
    double delta[3];
    mju_sub3(delta, d->xpos + 3 * arm.gripper_body, d->mocap_pos + 3 * arm.mocap);
    mju_rotVecQuat(arm.weld_pos.data(), delta, inverse_quat);
    mju_mulQuat(arm.weld_quat.data(), inverse_quat, d->xquat + 4 * arm.gripper_body);
  }
  Reset(0);
}

void AlohaSim::ApplyStartPose() {
  mjData* d = data_.get();
  for (int side = 0; side < 2; ++side) {
    const ArmIndex& arm = arms_[side];
    for (int j = 0; j < 6; ++j) {
      const double q = robot_.start_pose[aloha::JointIndex(static_cast<aloha::Side>(side),
                                                           static_cast<aloha::ArmJoint>(j))];
      d->qpos[arm.joint_qpos[j]] = q;
    }
    d->qpos[arm.finger_qpos] = kStartFingerPositionM;
    d->qpos[arm.finger_qpos + 1] = -kStartFingerPositionM;
  }
}

void AlohaSim::Reset(uint64_t seed) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);
  seed_ = seed;
  ApplyStartPose();
  const std::vector<ObjectPose> objects = SampleObjectPoses(task_, seed);
  SetObjectPoses(objects);
  disturbance_.Reset(seed, objects);
  mj_forward(m, d);
  // Hold the start pose: targets = the state the episode starts in.
  SetCommand(State().position.data());
  for (int side = 0; side < 2; ++side) {
    if (arms_[side].mocap < 0) continue;
    double position[3], quaternion[4];
    CurrentMocapPose(side, position, quaternion);
    SetMocapPose(side, position, quaternion);
  }
  tick_ = 0;
  reward_stage_ = 0;
  max_reward_stage_ = 0;
  UpdateReward();
}

void AlohaSim::SetCommand(const double* position) {
  mjData* d = data_.get();
  for (int side = 0; side < 2; ++side) {
    const ArmIndex& arm = arms_[side];
    const int base = side * aloha::kJointsPerArm;
    for (int j = 0; j < 6; ++j) {
      if (arm.joint_actuator[j] >= 0) d->ctrl[arm.joint_actuator[j]] = position[base + j];
    }
    const double finger_m = robot_.FollowerPositionFromNormalized(
        position[aloha::JointIndex(static_cast<aloha::Side>(side), aloha::ArmJoint::kGripper)]);
    d->ctrl[arm.finger_actuator] = finger_m;
    d->ctrl[arm.mirror_actuator] = -finger_m;
  }
}

void AlohaSim::SetMocapPose(int arm, const double* position, const double* quaternion) {
  const int mocap = arms_.at(arm).mocap;
  if (mocap < 0) throw std::logic_error("SetMocapPose: the scene has no mocap bodies");
  mju_copy3(data_->mocap_pos + 3 * mocap, position);
  mju_copy4(data_->mocap_quat + 4 * mocap, quaternion);
  mju_normalize4(data_->mocap_quat + 4 * mocap);
}

void AlohaSim::CurrentMocapPose(int arm_index, double* position, double* quaternion) const {
  const ArmIndex& arm = arms_.at(arm_index);
  const mjData* d = data_.get();
  // gripper = mocap * weld  =>  mocap = gripper * weld^-1
  double weld_inverse[4];
  mju_negQuat(weld_inverse, arm.weld_quat.data());
  mju_mulQuat(quaternion, d->xquat + 4 * arm.gripper_body, weld_inverse);
  double offset[3];
  mju_rotVecQuat(offset, arm.weld_pos.data(), quaternion);
  mju_sub3(position, d->xpos + 3 * arm.gripper_body, offset);
}

void AlohaSim::Step() {
  for (int i = 0; i < kPhysicsStepsPerTick; ++i) mj_step(model_.get(), data_.get());
  ++tick_;
  disturbance_.Update(tick_, data_.get());
  UpdateReward();
}

void AlohaSim::UpdateReward() {
  reward_stage_ = RewardStage(task_, Contacts());
  max_reward_stage_ = std::max(max_reward_stage_, reward_stage_);
}

ContactSet AlohaSim::Contacts() const {
  ContactSet contacts;
  const mjData* d = data_.get();
  for (int i = 0; i < d->ncon; ++i) {
    contacts.Add(geom_names_[d->contact[i].geom1], geom_names_[d->contact[i].geom2]);
  }
  return contacts;
}

RigState AlohaSim::State() const {
  RigState state;
  const mjData* d = data_.get();
  const GripperCalibration& g = robot_.gripper;
  const double gripper_range_m = g.follower_position_open_m - g.follower_position_close_m;
  for (int side = 0; side < 2; ++side) {
    const ArmIndex& arm = arms_[side];
    const int base = side * aloha::kJointsPerArm;
    for (int j = 0; j < 6; ++j) {
      state.position[base + j] = d->qpos[arm.joint_qpos[j]];
      state.velocity[base + j] = d->qvel[arm.joint_dof[j]];
      state.effort[base + j] = arm.joint_actuator[j] >= 0 ? d->actuator_force[arm.joint_actuator[j]]
                                                          : d->qfrc_constraint[arm.joint_dof[j]];
    }
    const int gripper = base + static_cast<int>(aloha::ArmJoint::kGripper);
    state.position[gripper] = robot_.NormalizeFollowerPosition(d->qpos[arm.finger_qpos]);
    state.velocity[gripper] = d->qvel[arm.finger_dof] / gripper_range_m;
    state.effort[gripper] = robot_.FollowerGripperCurrentMa(d->actuator_force[arm.finger_actuator]);
  }
  return state;
}

std::vector<ObjectPose> AlohaSim::ObjectPoses() const {
  std::vector<ObjectPose> poses;
  for (int adr : object_qpos_) {
    ObjectPose pose;
    std::copy_n(data_->qpos + adr, 7, pose.begin());
    poses.push_back(pose);
  }
  return poses;
}

void AlohaSim::SetObjectPoses(const std::vector<ObjectPose>& poses) {
  if (poses.size() != object_qpos_.size()) {
    throw std::invalid_argument("SetObjectPoses: wrong number of objects for the task");
  }
  for (size_t i = 0; i < poses.size(); ++i) {
    std::copy(poses[i].begin(), poses[i].end(), data_->qpos + object_qpos_[i]);
  }
  mj_forward(model_.get(), data_.get());
}

int AlohaSim::CameraId(const std::string& name) const {
  int id = mj_name2id(model_.get(), mjOBJ_CAMERA, name.c_str());
  if (id < 0 && name == "front") id = mj_name2id(model_.get(), mjOBJ_CAMERA, "angle");
  return id;
}

}  // namespace msact::sim
