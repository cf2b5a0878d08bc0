#include "reach_ik.hpp"

#include "freefloat/common/random.hpp"
#include "freefloat/envs/reward.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <numbers>

namespace freefloat::envs::detail {
namespace {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxJoints>;

Vector6 pose_error(const Pose& target, const Pose& ee, double orientation_weight) {
  Vector6 e;
  e.head<3>() = target.position - ee.position;
  e.tail<3>() = orientation_weight * orientation_error_vector(target.orientation, ee.orientation);
  return e;
}

double wrap(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a <= -std::numbers::pi ? a + 2.0 * std::numbers::pi : a;
}

// One damped-least-squares descent from q (in place); returns the final weighted error norm.
double descend(const ModelDescription& model, const Pose& target, double w, JointVector& q,
               ArmState& scratch) {
  constexpr int kIterations = 80;
  constexpr double kStep = 1e-6;  // rad, finite-difference Jacobian
  constexpr double kDamping = 0.05;
  constexpr double kMaxJointStep = 0.3;  // rad per iteration: stay on one branch
  const Pose base;
  const int n = static_cast<int>(q.size());
  Jacobian jac(6, n);
  JointVector probe = q;
  JointVector dq = JointVector::Zero(n);
  double error = 0.0;
  for (int it = 0; it < kIterations; ++it) {
    forward_kinematics(model, base, q, scratch);
    const Pose ee = scratch.ee;
    const Vector6 e = pose_error(target, ee, w);
    error = e.norm();
    if (error < 1e-6) break;
    for (int j = 0; j < n; ++j) {
      probe = q;
      probe[j] += kStep;
      forward_kinematics(model, base, probe, scratch);
      jac.col(j) = (pose_error(target, ee, w) - pose_error(target, scratch.ee, w)) / kStep;
    }
    const Eigen::Matrix<double, 6, 6> jjt =
        jac * jac.transpose() + kDamping * kDamping * Eigen::Matrix<double, 6, 6>::Identity();
    dq = jac.transpose() * jjt.ldlt().solve(e);
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > kMaxJointStep) dq *= kMaxJointStep / largest;
    q += dq;
  }
  forward_kinematics(model, base, q, scratch);
  return pose_error(target, scratch.ee, w).norm();
}

}  // namespace

ReachIkResult solve_reach_ik(const ModelDescription& model, const Pose& target,
                             double orientation_weight, int random_seeds, common::Rng& rng,
                             JointVector& q, ArmState& scratch) {
  const int n = model.joint_count();
  JointVector best = JointVector::Zero(n);
  double best_error = descend(model, target, orientation_weight, best, scratch);
  JointVector trial(n);
  for (int s = 0; s < random_seeds && best_error > 1e-5; ++s) {
    for (int j = 0; j < n; ++j) trial[j] = rng.uniform(-0.5, 0.5) * std::numbers::pi;
    const double error = descend(model, target, orientation_weight, trial, scratch);
    if (error < best_error) {
      best_error = error;
      best = trial;
    }
  }
  q = best;
  for (int j = 0; j < n; ++j) q[j] = wrap(q[j]);
  forward_kinematics(model, Pose{}, q, scratch);
  ReachIkResult r;
  r.position_error = (target.position - scratch.ee.position).norm();
  r.orientation_error = orientation_error(target.orientation, scratch.ee.orientation);
  return r;
}

}  // namespace freefloat::envs::detail
