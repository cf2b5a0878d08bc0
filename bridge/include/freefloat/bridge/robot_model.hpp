// The FANUC M-20iD/25 as data: joint geometry, joint limits, speed limits,
// and the conversion between our joint convention and the controller's wire
// values (spec §8, shared/reference/testbed.md, docs/bridge.md).
//
//   RobotModel m = load_robot_model("configs/testbed/m20id25.yaml");
//   JointVector q = JointVector::Zero();                  // radians, URDF convention
//   WireJoints w = to_wire(q);                            // degrees, J3 relative to J2
//   JointVector back = from_wire(w);                      // == q
//
// Convention: JointVector holds J1..J6 in radians exactly as the ROS-Industrial
// URDF (fanuc_m20id_support, m20id25_macro.xacro) defines them, so
// J3 is absolute (not relative to J2). FANUC's controller measures J3
// relative to J2: on the wire J3_fanuc = J3 - J2 (write) and J3 = J3_fanuc + J2
// (read). Only to_wire/from_wire cross that boundary.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <string>

namespace freefloat::common {
class ConfigMap;
}

namespace freefloat::bridge {

inline constexpr int kRobotJoints = 6;
using JointVector = Eigen::Matrix<double, kRobotJoints, 1>;

// One revolute joint of the URDF chain: the joint frame is the parent frame
// moved by `origin_xyz` then rotated by `origin_rpy` (URDF fixed-axis
// roll-pitch-yaw, i.e. R = Rz(yaw)·Ry(pitch)·Rx(roll)); the joint turns about
// `axis` (unit, in the joint frame).
struct JointGeometry {
  Eigen::Vector3d origin_xyz = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d origin_rpy = Eigen::Vector3d::Zero();  // rad
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
};

// Joint limits in our convention (rad, rad/s, rad/s², rad/s³). Position and
// velocity limits are the published ones; acceleration and jerk are not
// public (testbed.md): the file gives conservative values, and a client
// should replace them by the controller's own (Stream Motion limit request)
// with with_controller_limits().
struct JointLimits {
  JointVector lower = JointVector::Zero();
  JointVector upper = JointVector::Zero();
  JointVector max_velocity = JointVector::Zero();
  JointVector max_acceleration = JointVector::Zero();
  JointVector max_jerk = JointVector::Zero();
};

struct RobotModel {
  std::string name;             // e.g. "fanuc-m20id25"
  std::string geometry_source;  // where the numbers came from (printed in docs and logs)
  std::array<JointGeometry, kRobotJoints> joints;
  // Flange (tool0) in the frame of link 6; identity for the M-20iD/25.
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();
  JointLimits limits;
  // Optional OPW parameters (a1, a2, b, c1, c2, c3, c4 in m; offsets in rad;
  // sign corrections ±1) for the analytical IK; has_opw false if absent.
  bool has_opw = false;
  std::array<double, 7> opw{};
  JointVector opw_offsets = JointVector::Zero();
  JointVector opw_signs = JointVector::Ones();
};

// Reads a robot description (format in docs/bridge.md, example
// configs/testbed/m20id25.yaml). Degrees in the file, radians in the struct.
// Throws common::ConfigError naming the file, key, value and allowed range
// (e.g. lower >= upper, a non-positive speed, an axis of zero length, an
// unknown key).
RobotModel load_robot_model(const std::string& path);
RobotModel parse_robot_model(const common::ConfigMap& map);

// How far above the model file's (conservative) acceleration and jerk
// limits a controller's reply may raise them.
inline constexpr double kMaxControllerLimitFactor = 4.0;

// A copy of `limits` with acceleration/jerk/velocity replaced by the
// controller's (deg/s, deg/s², deg/s³ per axis, as a Stream Motion limit
// request returns them; J3 values apply to our J3 as they are). A reading
// that is not positive and finite throws std::invalid_argument naming the
// axis; a controller limit above the file's velocity limit keeps the file's,
// and acceleration and jerk are capped at kMaxControllerLimitFactor times
// the file's.
JointLimits with_controller_limits(const JointLimits& limits, const JointVector& velocity_deg_s,
                                   const JointVector& acceleration_deg_s2,
                                   const JointVector& jerk_deg_s3);

// The 9 joint fields of a Stream Motion packet (degrees; axes 7-9 unused = 0).
using WireJoints = std::array<float, 9>;

// Our radians -> wire degrees with J3_fanuc = J3 - J2. Throws
// std::invalid_argument for a non-finite value (naming the joint).
WireJoints to_wire(const JointVector& q);
// Wire degrees -> our radians with J3 = J3_fanuc + J2 (axes 7-9 ignored).
// Throws std::invalid_argument for a non-finite value in J1..J6.
JointVector from_wire(const WireJoints& wire);

// True when every joint is inside [lower, upper] (inclusive).
bool within_position_limits(const JointLimits& limits, const JointVector& q);

}  // namespace freefloat::bridge
