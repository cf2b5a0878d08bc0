// Forward and inverse kinematics of a 6-joint industrial arm (the FANUC
// M-20iD/25 of robot_model.hpp): FK from the URDF chain, IK by Ceres least
// squares seeded from the analytical OPW branches and from the caller's seed,
// every solution checked against the joint limits (docs/bridge.md).
//
//   Kinematics kin(load_robot_model("configs/testbed/m20id25.yaml"));
//   Eigen::Isometry3d flange = kin.forward(q);          // flange in the robot base frame
//   IkResult r = kin.inverse(flange, q_previous);        // never throws for a bad pose
//   if (!r) throw std::runtime_error(r.error);           // "unreachable: residual 0.21 m ..."
//   JointVector q_next = r.best();                       // the solution closest to q_previous
//   JointVector q2 = kin.inverse_or_throw(flange, q_previous);   // IkError on failure
//
// Thread safety: a Kinematics is immutable; const methods may run in parallel.
#pragma once

#include "freefloat/bridge/robot_model.hpp"

#include <Eigen/Geometry>

#include <stdexcept>
#include <string>
#include <vector>

namespace freefloat::bridge {

// Thrown by inverse_or_throw; what() names the pose and the residual.
class IkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct IkOptions {
  double position_tolerance = 1e-6;     // m: a solution's flange position error must be below
  double orientation_tolerance = 1e-6;  // rad: and its orientation error (angle of R_err)
  int max_iterations = 100;             // Ceres iterations per start
  bool analytic_seeds = true;           // also start from every OPW branch (if the model has OPW)
  // Starts near the seed: the seed itself plus this many seeds perturbed by
  // up to seed_spread rad per joint (deterministic), to find nearby branches.
  int perturbed_seeds = 4;
  double seed_spread = 0.5;
  // Solutions closer than this (max |Δq|, rad) are the same solution.
  double duplicate_tolerance = 1e-4;
};

struct IkSolution {
  JointVector q = JointVector::Zero();
  double position_error = 0.0;     // m
  double orientation_error = 0.0;  // rad
  double distance = 0.0;           // max_i |q_i - reference_i|, rad
};

struct IkResult {
  // Every distinct solution inside the joint limits, closest to the
  // reference first. Empty when the pose is unreachable.
  std::vector<IkSolution> solutions;
  // The smallest residual reached by any start (also when unreachable).
  double best_position_residual = 0.0;     // m
  double best_orientation_residual = 0.0;  // rad
  // Empty on success; otherwise a user-facing message naming the target
  // position, the residual and whether joint limits excluded solutions.
  std::string error;

  explicit operator bool() const { return !solutions.empty(); }
  const JointVector& best() const { return solutions.front().q; }  // only if ok
};

class Kinematics {
 public:
  explicit Kinematics(RobotModel model);

  const RobotModel& model() const { return model_; }

  // Flange pose in the robot base frame.
  Eigen::Isometry3d forward(const JointVector& q) const;
  // Frames of joints 1..6 (after the joint rotation) and the flange, 7 in all.
  std::array<Eigen::Isometry3d, kRobotJoints + 1> frames(const JointVector& q) const;

  // All solutions for `flange_target`, closest to `reference` (normally the
  // previous command) first. Non-finite input gives an error result.
  IkResult inverse(const Eigen::Isometry3d& flange_target, const JointVector& reference,
                   const IkOptions& options = {}) const;
  // inverse(...).best(), or IkError with inverse's message.
  JointVector inverse_or_throw(const Eigen::Isometry3d& flange_target, const JointVector& reference,
                               const IkOptions& options = {}) const;

  // The analytical OPW solutions (up to 8 branches, each also shifted by
  // ±2π where the limits allow), unrefined and unfiltered by limits; empty
  // if the model has no OPW parameters. For cross-checks and seeding.
  std::vector<JointVector> inverse_analytic(const Eigen::Isometry3d& flange_target) const;

 private:
  RobotModel model_;
};

// Position error (m) and orientation error (rad, angle of a^-1 b) between poses.
double position_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
double orientation_error(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace freefloat::bridge
