// The Cartesian half of the safety layer (docs/bridge.md "Workspace"): the
// joint limits keep each robot inside its own range, this keeps the two
// robots out of the volumes the testbed file forbids (the floor, a table, a
// wall) and away from each other. Checked on every sample of both planned
// trajectories before anything streams (plan_mission), since what streams
// is exactly those samples.
//
//   WorkspaceCheck w = check_workspace(testbed, robot_a, robot_b, plan_a, plan_b);
//   // throws SafetyError naming the robot, the point, the sample and the box
//   // or the distance; w.min_separation_m is the closest the robots came.
//
// Points checked on each robot: the elbow (joint 3), the wrist centre
// (joint 5), the flange and the tool point (robot_a_tool / robot_b_tool),
// in the inertial frame through robot_a_base / robot_b_base. Keep-out
// volumes apply to all four; the separation to the first three of each,
// since the two tool points are meant to meet (that is the capture).
#pragma once

#include "freefloat/bridge/equivalence.hpp"
#include "freefloat/bridge/kinematics.hpp"
#include "freefloat/bridge/safety.hpp"
#include "freefloat/bridge/trajectory.hpp"

#include <Eigen/Core>

#include <array>
#include <string>

namespace freefloat::bridge {

// The named points of one robot at one configuration, inertial frame.
struct RobotPoints {
  static constexpr std::array<const char*, 4> kNames = {"elbow", "wrist", "flange", "tool"};
  std::array<Eigen::Vector3d, 4> at;
};

RobotPoints robot_points(const Kinematics& robot, const Eigen::Isometry3d& base,
                         const Eigen::Isometry3d& tool, const JointVector& q);

struct WorkspaceCheck {
  double min_separation_m = 0.0;  // closest pair of the two robots' elbow/wrist/flange points
  std::size_t samples = 0;        // samples checked (the longer trajectory's)
};

// Every sample k of the two trajectories (the shorter one holds its last
// sample). Throws SafetyError on the first violation; an empty keep-out list
// and min_separation_m 0 check nothing but still measure the separation.
WorkspaceCheck check_workspace(const TestbedConfig& testbed, const Kinematics& robot_a,
                               const Kinematics& robot_b, const JointTrajectory& a,
                               const JointTrajectory& b);

}  // namespace freefloat::bridge
