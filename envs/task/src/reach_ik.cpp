#include "reach_ik.hpp"

#include "angles.hpp"
#include "freefloat/common/random.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace freefloat::envs::detail {
namespace {

constexpr double kPi = std::numbers::pi;
// Stage 1: orientation weighted 0.5 m/rad (15°, spec §4's ϑ0, counts as 0.13 m).
constexpr double kOrientationWeight = 0.5;
// Stage 2: d above 0.99·d0 costs 100 per m (ϑ in rad), then, from there, d
// above 0.999·d0 costs 1000 per m (a stiff hinge from the start makes the
// descent crawl along it). The pull of d towards 0 is weak enough (0.05 per m)
// not to move the frontier measurably.
constexpr double kFrontierFraction = 0.99;
constexpr double kHingeWeight = 100.0;
constexpr double kTightFraction = 0.999;
constexpr double kTightHingeWeight = 1000.0;
constexpr double kPull = 0.05;
// Collision penalties: 100 per m below threshold + margin (1 cm counts as 1 rad).
constexpr double kCollisionWeight = 100.0;
constexpr double kCollisionMargin = 1e-3;  // m, so that the exact check passes
// Levenberg–Marquardt.
constexpr int kMaxIterations = 100;
constexpr double kFdStep = 1e-7;       // rad, forward differences
constexpr double kMaxJointStep = 0.5;  // rad per iteration: stay on one branch
constexpr double kExact = 1e-6;        // d (m) and ϑ (rad) below this: the pose itself

}  // namespace

ReachSolver::ReachSolver(const ModelDescription& model, const RewardConfig& reward,
                         double obstacle_radius)
    : model_(&model), reward_(reward), obstacle_radius_(obstacle_radius) {
  if (model.links.size() > static_cast<std::size_t>(kMaxLinks) ||
      model.joint_count() > kMaxJoints) {
    throw std::invalid_argument("reach solver: model '" + model.name + "' has more than " +
                                std::to_string(kMaxLinks) + " links or " +
                                std::to_string(kMaxJoints) + " joints");
  }
  links_ = static_cast<int>(model.links.size());
  for (int k = 0; k < links_; ++k) {
    const LinkDescription& link = model.links[static_cast<std::size_t>(k)];
    joint_of_link_[k] = link.joint_type == JointType::kRevolute ? joints_++ : -1;
    axis_[k] = link.joint_axis.normalized();
    length_[k] = link.length;
    radii_[k] = link.radius;
  }
  mount_ = model.mount_point();
  base_size_ = model.base.size;
  arm_.link_count = links_;
  arm_.link_com.resize(3, links_);
  arm_.link_proximal.resize(3, links_);
  arm_.link_distal.resize(3, links_);
  probe_.setZero(joints_);
  trial_.setZero(joints_);
  step_.setZero(joints_);
  stage_.q.setZero(joints_);
}

void ReachSolver::kinematics(const JointVector& q) {
  // The recursion of forward_kinematics (envs/physics), without its
  // per-call setup: base at the origin with identity attitude.
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d joint_point = mount_;
  for (int k = 0; k < links_; ++k) {
    const int j = joint_of_link_[k];
    if (j >= 0) rotation = rotation * Eigen::AngleAxisd(q[j], axis_[k]).toRotationMatrix();
    const Eigen::Vector3d along = rotation.col(2) * (0.5 * length_[k]);
    arm_.link_proximal.col(k) = joint_point;
    arm_.link_com.col(k) = joint_point + along;
    joint_point += 2.0 * along;
    arm_.link_distal.col(k) = joint_point;
  }
  arm_.ee.position = joint_point;
  arm_.ee.orientation = Eigen::Quaterniond(rotation);
}

void ReachSolver::residual(const ReachTask& task, Stage stage, const JointVector& q, Residual& r) {
  kinematics(q);
  const Eigen::Vector3d dp = task.target.position - arm_.ee.position;
  int i = 0;
  r.resize(kMaxResiduals);
  if (stage == Stage::kPose) {
    r.segment<3>(0) = dp;
    i = 3;
    if (reward_.success_needs_orientation) {
      r.segment<3>(3) = kOrientationWeight *
                        orientation_error_vector(task.target.orientation, arm_.ee.orientation);
      i = 6;
    }
  } else {
    r.segment<3>(0) = orientation_error_vector(task.target.orientation, arm_.ee.orientation);
    const bool tight = stage == Stage::kFrontierTight;
    const double allowed = (tight ? kTightFraction : kFrontierFraction) * reward_.d0;
    r[3] = (tight ? kTightHingeWeight : kHingeWeight) * std::max(0.0, dp.norm() - allowed);
    r.segment<3>(4) = kPull * dp;
    i = 7;
  }
  // Collision hinges, the measures of ScenarioSampler::in_collision.
  const double self = links_ >= 3 ? min_self_distance(reward_.self_measure, arm_, radii_.data())
                                  : std::numeric_limits<double>::infinity();
  r[i++] = kCollisionWeight * std::max(0.0, reward_.d_l + kCollisionMargin - self);
  // The base cube lies below z = size/2: a link's clearance is at least its
  // height above that plane minus its radius, so the exact (costlier) measure
  // is needed only when some link comes near.
  const double base_threshold = reward_.base_margin + kCollisionMargin;
  bool near_base = false;
  for (int k = 1; k < links_ && !near_base; ++k) {
    const double low = std::min(arm_.link_proximal(2, k), arm_.link_distal(2, k));
    near_base = low - 0.5 * base_size_ - radii_[k] < base_threshold;
  }
  const double base = near_base ? min_base_clearance(arm_, radii_.data(), base_size_)
                                : std::numeric_limits<double>::infinity();
  r[i++] = kCollisionWeight * std::max(0.0, base_threshold - base);
  if (task.has_obstacle) {
    const double ob = min_obstacle_distance(reward_.obstacle_measure, arm_, radii_.data(),
                                            task.obstacle, obstacle_radius_);
    r[i++] = kCollisionWeight * std::max(0.0, reward_.d_ob + kCollisionMargin - ob);
  }
  r.conservativeResize(i);
}

void ReachSolver::minimise(const ReachTask& task, Stage stage, JointVector& q) {
  using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxJoints, kMaxJoints>;
  const int n = joints_;
  residual(task, stage, q, r_);
  double cost = r_.squaredNorm();
  double lambda = 1e-3;
  Square normal(n, n);
  Square damped(n, n);
  JointVector gradient(n);
  for (int it = 0; it < kMaxIterations && cost > 1e-24; ++it) {
    jac_.resize(r_.size(), n);
    for (int j = 0; j < n; ++j) {
      probe_ = q;
      probe_[j] += kFdStep;
      residual(task, stage, probe_, r_probe_);
      jac_.col(j) = (r_probe_ - r_) / kFdStep;
    }
    normal.noalias() = jac_.transpose() * jac_;
    gradient.noalias() = jac_.transpose() * r_;
    if (gradient.cwiseAbs().maxCoeff() < 1e-15) break;
    bool accepted = false;
    double improvement = 0.0;
    while (!accepted && lambda < 1e10) {
      damped = normal;
      damped.diagonal().array() += lambda;
      step_ = -damped.ldlt().solve(gradient);
      const double largest = step_.cwiseAbs().maxCoeff();
      if (largest > kMaxJointStep) step_ *= kMaxJointStep / largest;
      trial_ = q + step_;
      residual(task, stage, trial_, r_trial_);
      const double trial_cost = r_trial_.squaredNorm();
      if (trial_cost < cost) {
        accepted = true;
        improvement = cost - trial_cost;
        q = trial_;
        r_ = r_trial_;
        cost = trial_cost;
        lambda = std::max(lambda * 0.3, 1e-12);
      } else {
        lambda *= 4.0;
      }
    }
    if (!accepted) break;
    if (improvement < 1e-13 * cost && step_.cwiseAbs().maxCoeff() < 1e-9) break;
  }
}

bool ReachSolver::collision_free(const ReachTask& task, const JointVector& q) {
  forward_kinematics(*model_, Pose{}, q, exact_);
  const RewardConfig& r = reward_;
  if (min_self_distance(r.self_measure, exact_, radii_.data()) < r.d_l) return false;
  if (min_base_clearance(exact_, radii_.data(), base_size_) < r.base_margin) return false;
  if (task.has_obstacle && min_obstacle_distance(r.obstacle_measure, exact_, radii_.data(),
                                                 task.obstacle, obstacle_radius_) < r.d_ob) {
    return false;
  }
  return true;
}

void ReachSolver::judge(const ReachTask& task, const JointVector& q, ReachCandidate& out) {
  out.q = q;
  for (int j = 0; j < joints_; ++j) out.q[j] = wrap_angle(out.q[j]);
  out.collision_free = collision_free(task, out.q);  // leaves exact_ at out.q
  RewardTerms terms;
  evaluate_goal_terms(reward_, task.target, exact_.ee, -1.0, terms);
  out.d = terms.d;
  out.theta = terms.theta;
  out.within_d0 = terms.d < reward_.d0;
  out.success = terms.success;
}

bool ReachSolver::better(const ReachCandidate& a, const ReachCandidate& b) const {
  if (a.collision_free != b.collision_free) return a.collision_free;
  if (a.within_d0 != b.within_d0) return a.within_d0;
  if (a.within_d0 && reward_.success_needs_orientation && std::abs(a.theta - b.theta) > 1e-12) {
    return a.theta < b.theta;
  }
  return a.d < b.d;
}

namespace {

bool is_exact(const ReachCandidate& c, bool needs_orientation) {
  return c.collision_free && c.d < kExact && (!needs_orientation || c.theta < kExact);
}

}  // namespace

void ReachSolver::descend(const ReachTask& task, const JointVector& start, ReachCandidate& out) {
  if (start.size() != joints_) {
    throw std::invalid_argument("reach solver: " + std::to_string(start.size()) +
                                " start angles for a model with " + std::to_string(joints_) +
                                " joints");
  }
  JointVector q = start;
  minimise(task, Stage::kPose, q);
  judge(task, q, out);
  if (!reward_.success_needs_orientation || is_exact(out, true)) return;
  // The pose is out of reach (or only in collision): the smallest ϑ with d < d0.
  minimise(task, Stage::kFrontier, q);
  judge(task, q, stage_);
  if (better(stage_, out)) out = stage_;
  minimise(task, Stage::kFrontierTight, q);
  judge(task, q, stage_);
  if (better(stage_, out)) out = stage_;
}

void ReachSolver::solve(const ReachTask& task, int random_starts, common::Rng& rng,
                        ReachCandidate& best) {
  const bool needs_orientation = reward_.success_needs_orientation;
  JointVector start = JointVector::Zero(joints_);
  descend(task, start, best);
  ReachCandidate candidate;
  for (int s = 0; s < random_starts && !is_exact(best, needs_orientation); ++s) {
    for (int j = 0; j < joints_; ++j) start[j] = rng.uniform(-kPi, kPi);
    descend(task, start, candidate);
    if (better(candidate, best)) best = candidate;
  }
}

}  // namespace freefloat::envs::detail
