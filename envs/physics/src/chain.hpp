// The serial chain of a ModelDescription, precomputed once: which rigid body
// each part belongs to (links on fixed joints are merged into their parent),
// the merged bodies' mass properties, and the kinematic recursion shared by
// forward_kinematics and Physics.
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>

namespace freefloat::envs::detail {

// Parts: 0 = base, k = link k-1. A group is one rigid (ODE) body: the base
// with the links fixed to it, or a link on a revolute joint with the links
// fixed to it. In the home configuration every part frame has identity
// orientation, so a part's pose in its group frame is a pure translation.
inline constexpr int kMaxParts = kMaxLinks + 1;

struct Chain {
  int part_count = 0;
  int group_count = 0;
  int joint_count = 0;
  std::array<int, kMaxParts> group_of_part{};
  std::array<int, kMaxParts> joint_of_part{};  // -1: fixed (or the base)
  std::array<int, kMaxParts> root_part_of_group{};
  std::array<int, kMaxJoints> part_of_joint{};
  std::array<Eigen::Vector3d, kMaxParts> axis{};    // joint axis, parent (= child) frame
  std::array<double, kMaxParts> half_length{};      // 0 for the base
  std::array<Eigen::Vector3d, kMaxParts> offset{};  // part frame origin in its group frame
  std::array<double, kMaxParts> group_mass{};
  std::array<Eigen::Matrix3d, kMaxParts> group_inertia{};  // about the group CoM, group frame
  Eigen::Vector3d mount = Eigen::Vector3d::Zero();         // joint 1 point in the base frame
};

Chain build_chain(const ModelDescription& model);

// Pose of every part (frame origin: base centre, link CoM) for a base pose
// and joint angles; joint angles are indexed by revolute joint.
struct PartPoses {
  std::array<Eigen::Matrix3d, kMaxParts> rotation;
  std::array<Eigen::Vector3d, kMaxParts> position;
};
void part_poses(const Chain& chain, const Eigen::Matrix3d& base_rotation,
                const Eigen::Vector3d& base_position, const JointVector& q, PartPoses& out);

// Writes the kinematic fields of `out` (base, q, EE pose, link points) from part poses.
void write_kinematics(const Chain& chain, const PartPoses& poses, const JointVector& q,
                      ArmState& out);

}  // namespace freefloat::envs::detail
