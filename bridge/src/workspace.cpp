#include "freefloat/bridge/workspace.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

namespace freefloat::bridge {

namespace {

std::string vec(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << "(" << p.x() << ", " << p.y() << ", " << p.z()
    << ") m";
  return s.str();
}

std::string at_sample(std::size_t k, double cycle_s) {
  std::ostringstream s;
  s << "sample " << k << " (t = " << std::fixed << std::setprecision(3) << double(k) * cycle_s
    << " s)";
  return s.str();
}

// Elbow, wrist and flange: the separation's points (the tool points meet).
constexpr std::size_t kSeparationPoints = 3;

}  // namespace

RobotPoints robot_points(const Kinematics& robot, const Eigen::Isometry3d& base,
                         const Eigen::Isometry3d& tool, const JointVector& q) {
  const auto frames = robot.frames(q);
  const Eigen::Isometry3d flange = base * frames[kRobotJoints];
  RobotPoints p;
  p.at[0] = base * frames[2].translation();  // joint 3: the elbow
  p.at[1] = base * frames[4].translation();  // joint 5: the wrist centre
  p.at[2] = flange.translation();
  p.at[3] = (flange * tool).translation();
  return p;
}

WorkspaceCheck check_workspace(const TestbedConfig& testbed, const Kinematics& robot_a,
                               const Kinematics& robot_b, const JointTrajectory& a,
                               const JointTrajectory& b) {
  WorkspaceCheck out;
  out.samples = std::max(a.size(), b.size());
  out.min_separation_m = std::numeric_limits<double>::infinity();
  if (a.size() == 0 || b.size() == 0) return out;
  for (std::size_t k = 0; k < out.samples; ++k) {
    const RobotPoints pa =
        robot_points(robot_a, testbed.T_A, testbed.tool_A, a.position[std::min(k, a.size() - 1)]);
    const RobotPoints pb =
        robot_points(robot_b, testbed.T_B, testbed.tool_B, b.position[std::min(k, b.size() - 1)]);
    for (const auto& [robot, points] : {std::pair{"robot A", &pa}, std::pair{"robot B", &pb}}) {
      for (std::size_t i = 0; i < points->at.size(); ++i) {
        for (const KeepOutBox& box : testbed.keep_out) {
          if (box.contains(points->at[i])) {
            throw SafetyError("workspace: " + std::string(robot) + "'s " + RobotPoints::kNames[i] +
                              " at " + vec(points->at[i]) + " enters the keep-out box '" +
                              box.name + "' (" + vec(box.min) + " to " + vec(box.max) + ") at " +
                              at_sample(k, a.cycle_s) + " (testbed keep_out)");
          }
        }
      }
    }
    for (std::size_t i = 0; i < kSeparationPoints; ++i) {
      for (std::size_t j = 0; j < kSeparationPoints; ++j) {
        const double d = (pa.at[i] - pb.at[j]).norm();
        out.min_separation_m = std::min(out.min_separation_m, d);
        if (d < testbed.min_separation_m) {
          std::ostringstream m;
          m << std::fixed << std::setprecision(3) << "workspace: robot A's "
            << RobotPoints::kNames[i] << " and robot B's " << RobotPoints::kNames[j] << " come "
            << d << " m apart at " << at_sample(k, a.cycle_s) << ", below min_separation_m "
            << testbed.min_separation_m << " m (testbed)";
          throw SafetyError(m.str());
        }
      }
    }
  }
  return out;
}

}  // namespace freefloat::bridge
