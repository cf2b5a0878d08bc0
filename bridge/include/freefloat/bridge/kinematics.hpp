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
//   PathStep c = kin.continue_path(flange_next, q_previous);   // along a path (below)
//   if (c.ok && c.move_time_s <= dt * max_slowing) q_previous = c.q;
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

// One step along a path (Kinematics::continue_path).
struct PathStep {
  bool ok = false;                      // a solution inside the position limits exists
  JointVector q = JointVector::Zero();  // the chosen solution (when ok)
  // max_j |q_j - previous_j| / max_velocity_j: the shortest time the joints
  // need to get there at their top speeds, and the joint that sets it (0-based).
  double move_time_s = 0.0;
  int limiting_joint = -1;
  // The branch-continuous solution with position limits ignored: the same
  // branch choice with each joint at its whole-turn value nearest `previous`.
  // It differs from q when following the path would take a joint past its
  // range end (a wrist wound up by a spinning end-effector); has_unlimited is
  // false when the model has no OPW parameters (no limit-free solver).
  bool has_unlimited = false;
  JointVector unlimited = JointVector::Zero();
  double unlimited_move_time_s = 0.0;
  std::string error;  // why not ok: inverse()'s message for an unreachable pose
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
  // The solution that continues a path from `previous` (the last command):
  // every IK branch (the OPW branches, or inverse()'s solutions for a model
  // without OPW), each joint moved by whole turns to its value nearest
  // `previous` inside the limits (multi-turn unwrapping: J3, J4 and J6 of the
  // M-20iD/25 span more than a turn), and of all of those the one the joints
  // reach soonest at their top speeds. A branch change is chosen only when it
  // is quicker than staying on the branch, which is what a robot can follow;
  // the caller compares move_time_s with the time it has. Never throws.
  PathStep continue_path(const Eigen::Isometry3d& flange_target, const JointVector& previous,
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
