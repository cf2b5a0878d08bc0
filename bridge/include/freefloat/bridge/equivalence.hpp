// Kinematic equivalence (spec §8, thesis §3.2 eq. 4.18-4.23): the simulated
// end-effector and target poses become flange poses of the lab robots A
// (gripper + camera) and B (target mock-up).
//
//   TestbedConfig tb = load_testbed_config("configs/testbed/testbed.yaml");
//   Eigen::Isometry3d a = robot_a_flange(tb, EquivalenceMode::kInertial, T_EE, T_S);
//   Eigen::Isometry3d b = robot_b_flange(tb, EquivalenceMode::kInertial, T_T, T_S);
//
// Frames: T_EE, T_T, T_S are the simulated end-effector, target and
// spacecraft-base poses in the simulation's inertial frame (spec §1).
//   mode 1 (eq. 4.18, 4.20):  ^A T_EE = T_A^-1 T_EE,          ^B T_T = T_B^-1 T_T
//   mode 2 (eq. 4.22, 4.23):  ^A T_EE = ^A T_S T_S^-1 T_EE,   ^B T_T = ^B T_S T_S^-1 T_T
// where T_A, T_B are robot A's and B's base frames expressed in the inertial
// frame, and ^A T_S, ^B T_S are the constant base-relative transforms of mode 2.
// ^A T_EE is the pose of robot A's tool frame (the gripper/camera point that
// plays the EE); the flange is ^A T_EE · tool_A^-1. Likewise for B.
#pragma once

#include "freefloat/bridge/robot_model.hpp"

#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace freefloat::common {
class ConfigMap;
}

namespace freefloat::bridge {

enum class EquivalenceMode {
  kInertial = 1,      // robot bases fixed in the inertial frame (eq. 4.18-4.21)
  kBaseRelative = 2,  // robot bases fixed relative to the spacecraft base (eq. 4.22-4.23)
};

// "1"/"2" (or "inertial"/"base-relative") -> mode; anything else throws
// std::invalid_argument listing the allowed values.
EquivalenceMode parse_equivalence_mode(const std::string& text);

// An axis-aligned box in the inertial frame that no checked point of either
// robot may enter (key keep_out; workspace.hpp).
struct KeepOutBox {
  std::string name;
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() > min.array()).all() && (p.array() < max.array()).all();
  }
};

struct TestbedConfig {
  std::string source;                                        // file it was read from
  std::string robot_model = "m20id25.yaml";                  // robot file, relative to this file
  Eigen::Isometry3d T_A = Eigen::Isometry3d::Identity();     // robot A base in the inertial frame
  Eigen::Isometry3d T_B = Eigen::Isometry3d::Identity();     // robot B base in the inertial frame
  Eigen::Isometry3d A_T_S = Eigen::Isometry3d::Identity();   // mode 2: spacecraft base seen from A
  Eigen::Isometry3d B_T_S = Eigen::Isometry3d::Identity();   // mode 2: spacecraft base seen from B
  Eigen::Isometry3d tool_A = Eigen::Isometry3d::Identity();  // robot A flange -> EE (tool) frame
  Eigen::Isometry3d tool_B = Eigen::Isometry3d::Identity();  // robot B flange -> target frame
  // Camera frame in the simulated EE frame (for camera-frame target estimates).
  Eigen::Isometry3d camera_in_ee = Eigen::Isometry3d::Identity();
  // Rest positions of robots A and B (rad, our convention; degrees in the
  // file): the assumed live position of a dry run. A real run starts from
  // the position read from the controller, never from these.
  JointVector home_A = JointVector::Zero();
  JointVector home_B = JointVector::Zero();
  // Safety margin on the velocity/acceleration/jerk limits (key
  // safety_margin, 0.05..0.5, default 0.05 = testbed.md's "5 % or more"),
  // applied to the limits read from each controller (the file's limits only
  // in a dry run): the mission runner plans and checks every command with
  // at least this margin.
  double safety_margin = 0.05;
  // Cartesian limits (workspace.hpp): volumes no robot point may enter, and
  // the smallest distance allowed between the two robots' elbow, wrist and
  // flange points (m; 0: not checked).
  std::vector<KeepOutBox> keep_out;
  double min_separation_m = 0.0;
};

// Reads configs/testbed/testbed.yaml (format in docs/bridge.md): each
// transform as {xyz: [m,m,m], rpy_deg: [roll, pitch, yaw]} with
// R = Rz(yaw)·Ry(pitch)·Rx(roll). Throws common::ConfigError naming file and key.
TestbedConfig load_testbed_config(const std::string& path);
TestbedConfig parse_testbed_config(const common::ConfigMap& map);
// The robot model file named by the config, resolved relative to the config's directory.
std::string robot_model_path(const TestbedConfig& config);

// x, y, z (m), roll, pitch, yaw (rad) -> pose, R = Rz(yaw)·Ry(pitch)·Rx(roll).
Eigen::Isometry3d pose_from_xyz_rpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy);

// ^A T_EE (mode 1: T_A^-1 T_EE; mode 2: ^A T_S T_S^-1 T_EE): robot A's tool pose in its base frame.
Eigen::Isometry3d robot_a_tool_pose(const TestbedConfig& config, EquivalenceMode mode,
                                    const Eigen::Isometry3d& T_EE, const Eigen::Isometry3d& T_S);
// ^B T_T likewise for robot B and the target.
Eigen::Isometry3d robot_b_tool_pose(const TestbedConfig& config, EquivalenceMode mode,
                                    const Eigen::Isometry3d& T_T, const Eigen::Isometry3d& T_S);
// The flange poses to solve IK for: tool pose · tool^-1.
Eigen::Isometry3d robot_a_flange(const TestbedConfig& config, EquivalenceMode mode,
                                 const Eigen::Isometry3d& T_EE, const Eigen::Isometry3d& T_S);
Eigen::Isometry3d robot_b_flange(const TestbedConfig& config, EquivalenceMode mode,
                                 const Eigen::Isometry3d& T_T, const Eigen::Isometry3d& T_S);

}  // namespace freefloat::bridge
