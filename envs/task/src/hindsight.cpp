#include "freefloat/envs/hindsight.hpp"

#include "freefloat/envs/model.hpp"
#include "freefloat/envs/observation.hpp"
#include "freefloat/envs/reward.hpp"

#include "angles.hpp"

#include <stdexcept>
#include <string>

namespace freefloat::envs {
namespace {

Eigen::Quaterniond read_quaternion(const float* v) {
  return Eigen::Quaterniond(v[0], v[1], v[2], v[3]).normalized();
}

}  // namespace

GoalRelabeler::GoalRelabeler(const ScenarioConfig& scenario) : reward_(scenario.reward) {
  const std::string why =
      "hindsight relabelling cannot be used with scenario '" + scenario.name + "': ";
  if (scenario.noise.kind != NoiseKind::kNone) {
    throw std::invalid_argument(why +
                                "it has observation noise, so the observations do not hold the "
                                "true target, d and theta (set noise.kind: none or hindsight "
                                "off)");
  }
  if (scenario.terminate_on.success) {
    throw std::invalid_argument(why + "terminate_on.success makes termination depend on the goal");
  }
  const ObservationLayout layout = make_observation_layout(
      scenario_model(scenario).joint_count(), scenario.has_obstacle, scenario.observation);
  observation_size_ = layout.size();
  ee_position_ = layout.index("ee_x");
  ee_quaternion_ = layout.index("ee_qw");
  target_position_ = layout.index("target_x");
  target_quaternion_ = layout.index("target_qw");
  relative_ = layout.index("rel_x");
  d_ = layout.index("d");
  theta_ = layout.index("theta");
  if (scenario.observation.orientation_error) theta_vector_ = layout.index("theta_vx");
}

Pose GoalRelabeler::achieved_goal(const float* obs) const {
  Pose p;
  for (int i = 0; i < 3; ++i) p.position[i] = obs[ee_position_ + i];
  p.orientation = read_quaternion(obs + ee_quaternion_);
  return p;
}

Pose GoalRelabeler::target_of(const float* obs) const {
  Pose p;
  for (int i = 0; i < 3; ++i) p.position[i] = obs[target_position_ + i];
  p.orientation = read_quaternion(obs + target_quaternion_);
  return p;
}

void GoalRelabeler::write_goal(float* obs, const Pose& goal) const {
  const Pose ee = achieved_goal(obs);
  const Eigen::Quaterniond q = detail::sign_fixed(goal.orientation.normalized());
  for (int i = 0; i < 3; ++i) {
    obs[target_position_ + i] = static_cast<float>(goal.position[i]);
    obs[relative_ + i] = static_cast<float>(goal.position[i] - ee.position[i]);
  }
  // The EE quaternion's sign follows the goal's hemisphere, as the env
  // writes it (docs/observation.md).
  if (ee.orientation.dot(q) < 0.0) {
    for (int i = 0; i < 4; ++i) obs[ee_quaternion_ + i] = -obs[ee_quaternion_ + i];
  }
  obs[target_quaternion_ + 0] = static_cast<float>(q.w());
  obs[target_quaternion_ + 1] = static_cast<float>(q.x());
  obs[target_quaternion_ + 2] = static_cast<float>(q.y());
  obs[target_quaternion_ + 3] = static_cast<float>(q.z());
  obs[d_] = static_cast<float>((goal.position - ee.position).norm());
  obs[theta_] = static_cast<float>(orientation_error(q, ee.orientation));
  if (theta_vector_ >= 0) {
    const Eigen::Vector3d v = orientation_error_vector(q, ee.orientation);
    for (int i = 0; i < 3; ++i) obs[theta_vector_ + i] = static_cast<float>(v[i]);
  }
}

float GoalRelabeler::relabel(float* obs, float* next_obs, float reward, const Pose& goal) const {
  // The original goal terms, from the observations the env wrote.
  RewardTerms original;
  const double previous_d = static_cast<double>(obs[d_]);
  const double previous_theta = static_cast<double>(obs[theta_]);
  evaluate_goal_terms(reward_, target_of(next_obs), achieved_goal(next_obs), previous_d,
                      previous_theta, original);
  write_goal(obs, goal);
  write_goal(next_obs, goal);
  RewardTerms relabelled;
  const double new_previous_d = static_cast<double>(obs[d_]);
  const double new_previous_theta = static_cast<double>(obs[theta_]);
  evaluate_goal_terms(reward_, goal, achieved_goal(next_obs), new_previous_d, new_previous_theta,
                      relabelled);
  return static_cast<float>(static_cast<double>(reward) - goal_reward(original) +
                            goal_reward(relabelled));
}

}  // namespace freefloat::envs
