// Inverse kinematics of the arm with the base at the origin and identity
// attitude (as ScenarioSampler places it at reset): joint angles that put the
// EE on a target pose, or, where the pose is out of reach, as close to it as
// the task's success rule asks, without self-collision, link-base contact or
// obstacle contact under the task's own measures (RewardConfig: d_l,
// base_margin, d_ob; ScenarioSampler::in_collision).
//
// One solver serves the training starts (ScenarioSampler, training_starts)
// and `freefloat reachability` (reachability.hpp). The dynamics never use it.
//
// A local search (descend) is a Levenberg–Marquardt descent in joint space
// with a forward-difference Jacobian, in two stages:
//   1. the 6-D pose error (position in m, orientation 0.5 m/rad; position
//      only when success does not need the orientation), plus hinge
//      penalties for the collision measures;
//   2. only when stage 1 did not end on the pose collision-free and success
//      needs the orientation: the orientation error (rad) with a hinge
//      penalty on d above 0.99·d0 (then, from that result, a stiffer one
//      above 0.999·d0), a weak pull of d towards 0 and the same collision
//      penalties, i.e. the smallest ϑ with d < d0.
// Every stage's result is checked with the task's exact measures; the better
// one (better()) is kept. solve() runs it from home and from random starts.
// Everything is fixed-size: no heap allocation per call.
#pragma once

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/reward.hpp"

#include <Eigen/Core>

#include <array>

namespace freefloat::common {
class Rng;
}

namespace freefloat::envs::detail {

// What a configuration is judged against: the target pose, and the obstacle.
struct ReachTask {
  Pose target;
  bool has_obstacle = false;
  Eigen::Vector3d obstacle = Eigen::Vector3d::Zero();
};

struct ReachCandidate {
  JointVector q;                // wrapped to (-pi, pi]
  double d = 0.0;               // m, eq. 4.38
  double theta = 0.0;           // rad, eq. 4.40-4.41
  bool collision_free = false;  // the task's measures (ScenarioSampler::in_collision)
  bool within_d0 = false;       // d < d0
  bool success = false;         // the reward's success rule (evaluate_goal_terms) at q
};

class ReachSolver {
 public:
  // `reward` gives d0, ϑ0, the success rule and the collision measures and
  // thresholds; `obstacle_radius` is the scenario's. `model` must outlive the
  // solver (it is not copied, so constructing one allocates nothing). Throws
  // std::invalid_argument for a model beyond kMaxLinks / kMaxJoints.
  ReachSolver(const ModelDescription& model, const RewardConfig& reward, double obstacle_radius);

  int joint_count() const { return joints_; }

  // One local search from `start` (two stages, above); `out` gets the better
  // stage result.
  void descend(const ReachTask& task, const JointVector& start, ReachCandidate& out);

  // Best of home plus `random_starts` starts with every joint uniform in
  // [-pi, pi) drawn from `rng`. Stops early once a collision-free candidate
  // has the pose itself (d and, if needed, ϑ below 1e-6): nothing can beat it.
  void solve(const ReachTask& task, int random_starts, common::Rng& rng, ReachCandidate& best);

  // The task's own collision checks at q (ScenarioSampler::in_collision):
  // true when there is no self-collision, link-base contact or obstacle contact.
  bool collision_free(const ReachTask& task, const JointVector& q);

  // Fills d, theta, collision_free, within_d0, success for q (wrapped first).
  void judge(const ReachTask& task, const JointVector& q, ReachCandidate& out);

  // Ranking: collision-free first; then d < d0; among those, the smaller ϑ
  // when success needs the orientation (ties: the smaller d), else the
  // smaller d; outside d0, the smaller d.
  bool better(const ReachCandidate& a, const ReachCandidate& b) const;

 private:
  static constexpr int kMaxResiduals = 10;
  using Residual = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxResiduals, 1>;
  using Jacobian =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxResiduals, kMaxJoints>;
  enum class Stage { kPose, kFrontier, kFrontierTight };

  void kinematics(const JointVector& q);  // fills arm_ (links, EE) from q
  void residual(const ReachTask& task, Stage stage, const JointVector& q, Residual& r);
  // Levenberg–Marquardt on `stage` from q (in place).
  void minimise(const ReachTask& task, Stage stage, JointVector& q);

  const ModelDescription* model_;  // for forward_kinematics in the exact checks
  RewardConfig reward_;
  double obstacle_radius_ = 0.1;
  int links_ = 0;
  int joints_ = 0;
  std::array<int, kMaxLinks> joint_of_link_{};  // -1: fixed
  std::array<Eigen::Vector3d, kMaxLinks> axis_{};
  std::array<double, kMaxLinks> length_{};
  std::array<double, kMaxLinks> radii_{};
  Eigen::Vector3d mount_ = Eigen::Vector3d::Zero();
  double base_size_ = 0.0;
  ArmState arm_;    // the solver's own fast kinematics
  ArmState exact_;  // forward_kinematics, for judge()
  // Scratch of the descent (fixed capacity).
  JointVector probe_;
  JointVector trial_;
  JointVector step_;
  Residual r_;
  Residual r_probe_;
  Residual r_trial_;
  Jacobian jac_;
  ReachCandidate stage_;
};

}  // namespace freefloat::envs::detail
