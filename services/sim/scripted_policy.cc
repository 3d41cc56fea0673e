#include "services/sim/scripted_policy.h"

#include <cmath>

namespace msact::sim {
namespace {

using Quat = std::array<double, 4>;
using Vec3 = std::array<double, 3>;

Quat AxisAngleDeg(const Vec3& axis, double degrees) {
  const double half = degrees * M_PI / 360.0;
  return {std::cos(half), axis[0] * std::sin(half), axis[1] * std::sin(half),
          axis[2] * std::sin(half)};
}

// Hamilton product a * b (pyquaternion's `*`).
Quat Multiply(const Quat& a, const Quat& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

Vec3 Add(const std::array<double, 7>& pose, const Vec3& offset) {
  return {pose[0] + offset[0], pose[1] + offset[1], pose[2] + offset[2]};
}
Vec3 Add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }

Waypoint MakeWaypoint(int tick, const Vec3& position, const Quat& quaternion, double gripper) {
  return {tick, {position, quaternion, gripper}};
}

}  // namespace

ScriptedTrajectory::ScriptedTrajectory(TaskId task, const std::vector<ObjectPose>& objects,
                                       const EeTarget& left_start, const EeTarget& right_start) {
  const Vec3 y_axis = {0, 1, 0};
  const Quat identity = {1, 0, 0, 0};
  left_.push_back({0, {left_start.position, left_start.quaternion, 0}});  // sleep
  right_.push_back({0, {right_start.position, right_start.quaternion, 0}});
  if (task == TaskId::kTransferCube) {
    const ObjectPose& box = objects.at(0);
    const Quat pick = Multiply(right_start.quaternion, AxisAngleDeg(y_axis, -60));
    const Quat meet_left = AxisAngleDeg({1, 0, 0}, 90);
    const Vec3 meet = {0, 0.5, 0.25};
    left_.push_back(
        MakeWaypoint(100, Add(meet, {-0.1, 0, -0.02}), meet_left, 1));  // approach meet point
    left_.push_back(
        MakeWaypoint(260, Add(meet, {0.02, 0, -0.02}), meet_left, 1));  // move to meet point
    left_.push_back(MakeWaypoint(310, Add(meet, {0.02, 0, -0.02}), meet_left, 0));  // close gripper
    left_.push_back(MakeWaypoint(360, Add(meet, {-0.1, 0, -0.02}), identity, 0));   // move left
    left_.push_back(MakeWaypoint(400, Add(meet, {-0.1, 0, -0.02}), identity, 0));   // stay
    right_.push_back(MakeWaypoint(90, Add(box, {0, 0, 0.08}), pick, 1));     // approach the cube
    right_.push_back(MakeWaypoint(130, Add(box, {0, 0, -0.015}), pick, 1));  // go down
    right_.push_back(MakeWaypoint(170, Add(box, {0, 0, -0.015}), pick, 0));  // close gripper
    right_.push_back(MakeWaypoint(200, Add(meet, {0.05, 0, 0}), pick, 0));   // approach meet point
    right_.push_back(MakeWaypoint(220, meet, pick, 0));                      // move to meet point
    right_.push_back(MakeWaypoint(310, meet, pick, 1));                      // open gripper
    right_.push_back(MakeWaypoint(360, Add(meet, {0.1, 0, 0}), pick, 1));    // move right
    right_.push_back(MakeWaypoint(400, Add(meet, {0.1, 0, 0}), pick, 1));    // stay
  } else {
    const ObjectPose& peg = objects.at(0);
    const ObjectPose& socket = objects.at(1);
    // ACT derives both pick orientations from the right arm's start orientation.
    const Quat pick_right = Multiply(right_start.quaternion, AxisAngleDeg(y_axis, -60));
    const Quat pick_left = Multiply(right_start.quaternion, AxisAngleDeg(y_axis, 60));
    const Vec3 meet = {0, 0.5, 0.15};
    // ACT lifts the peg 7.15 mm to meet its meshes' socket; our primitive fingers hold the peg
    // and the socket at other depths, and 17.7 mm centres the peg in the socket opening.
    const double lift_right_m = 0.0177;
    left_.push_back(
        MakeWaypoint(120, Add(socket, {0, 0, 0.08}), pick_left, 1));  // approach the socket
    left_.push_back(MakeWaypoint(170, Add(socket, {0, 0, -0.03}), pick_left, 1));  // go down
    left_.push_back(MakeWaypoint(220, Add(socket, {0, 0, -0.03}), pick_left, 0));  // close gripper
    left_.push_back(
        MakeWaypoint(285, Add(meet, {-0.1, 0, 0}), pick_left, 0));  // approach meet point
    left_.push_back(MakeWaypoint(340, Add(meet, {-0.05, 0, 0}), pick_left, 0));  // insertion
    left_.push_back(MakeWaypoint(400, Add(meet, {-0.05, 0, 0}), pick_left, 0));
    right_.push_back(MakeWaypoint(120, Add(peg, {0, 0, 0.08}), pick_right, 1));  // approach the peg
    right_.push_back(MakeWaypoint(170, Add(peg, {0, 0, -0.03}), pick_right, 1));  // go down
    right_.push_back(MakeWaypoint(220, Add(peg, {0, 0, -0.03}), pick_right, 0));  // close gripper
    right_.push_back(MakeWaypoint(285, Add(meet, {0.1, 0, lift_right_m}), pick_right, 0));
    right_.push_back(
        MakeWaypoint(340, Add(meet, {0.05, 0, lift_right_m}), pick_right, 0));  // insertion
    right_.push_back(MakeWaypoint(400, Add(meet, {0.05, 0, lift_right_m}), pick_right, 0));
  }
}

EeTarget ScriptedTrajectory::At(int arm, int tick) const {
  const std::vector<Waypoint>& path = waypoints(arm);
  if (tick <= path.front().tick) return path.front().target;
  for (size_t i = 1; i < path.size(); ++i) {
    if (tick > path[i].tick) continue;
    const Waypoint& a = path[i - 1];
    const Waypoint& b = path[i];
    const double f = static_cast<double>(tick - a.tick) / (b.tick - a.tick);
    EeTarget out;
    for (int k = 0; k < 3; ++k)
      out.position[k] = a.target.position[k] + f * (b.target.position[k] - a.target.position[k]);
    for (int k = 0; k < 4; ++k) {
      out.quaternion[k] =
          a.target.quaternion[k] + f * (b.target.quaternion[k] - a.target.quaternion[k]);
    }
    out.gripper = a.target.gripper + f * (b.target.gripper - a.target.gripper);
    return out;
  }
  return path.back().target;
}

}  // namespace msact::sim
