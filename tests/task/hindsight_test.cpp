// GoalRelabeler: a relabelled transition equals the transition an env whose
// target *is* the new goal produces from the same start with the same torques.
#include "freefloat/envs/hindsight.hpp"

#include "freefloat/envs/env.hpp"

#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include "task_test_util.hpp"

namespace freefloat::envs {
namespace {

using test_support::with;

Eigen::VectorXf torques_at(int k) {
  Eigen::VectorXf a(6);
  for (int j = 0; j < 6; ++j) a[j] = 0.8f * static_cast<float>(std::sin(0.05 * k + j));
  return a;
}

std::vector<Eigen::VectorXf> run(Env& env, int steps, std::vector<float>& rewards) {
  std::vector<Eigen::VectorXf> obs{env.reset(3).obs};
  for (int k = 0; k < steps; ++k) {
    const auto s = env.step(torques_at(k));
    obs.push_back(s.obs);
    rewards.push_back(static_cast<float>(s.reward));
  }
  return obs;
}

void expect_relabel_matches_env_with_that_target(const std::string& features) {
  // A reward with every goal term on, distance-change guidance included.
  const std::string reward =
      "reward: {k_d: 0.3, k_theta: 0.002, k_dd: 5, k_dtheta: 0.02, shaping_gamma: 0.99, d0: 2.0, "
      "theta0_deg: 60, r_d: 1, r_theta: 2, p_j: 0.001}";
  Env chase(with("reach", reward + "\n" + features));
  std::vector<float> chase_rewards;
  const auto chase_obs = run(chase, 40, chase_rewards);
  const GoalRelabeler relabel(with("reach", reward + "\n" + features));
  ASSERT_EQ(relabel.observation_size(), chase.observation_size());

  // The goal: where the EE was at step 30.
  const Pose goal = relabel.achieved_goal(chase_obs[30].data());
  std::ostringstream target;
  target.precision(9);
  target << "target: {position: [" << goal.position.x() << ", " << goal.position.y() << ", "
         << goal.position.z() << "], orientation: [" << goal.orientation.w() << ", "
         << goal.orientation.x() << ", " << goal.orientation.y() << ", " << goal.orientation.z()
         << "]}";
  Env reference(with("reach", reward + "\n" + features + "\n" + target.str()));
  std::vector<float> reference_rewards;
  const auto reference_obs = run(reference, 40, reference_rewards);

  int bonus_steps = 0;
  for (int k = 0; k < 40; ++k) {
    Eigen::VectorXf obs = chase_obs[static_cast<std::size_t>(k)];
    Eigen::VectorXf next = chase_obs[static_cast<std::size_t>(k + 1)];
    const float r =
        relabel.relabel(obs.data(), next.data(), chase_rewards[static_cast<std::size_t>(k)], goal);
    for (int i = 0; i < obs.size(); ++i) {
      ASSERT_NEAR(obs[i], reference_obs[static_cast<std::size_t>(k)][i], 2e-5) << "k " << k;
      ASSERT_NEAR(next[i], reference_obs[static_cast<std::size_t>(k + 1)][i], 2e-5) << "k " << k;
    }
    EXPECT_NEAR(r, reference_rewards[static_cast<std::size_t>(k)], 1e-4) << "step " << k;
    if (reference_rewards[static_cast<std::size_t>(k)] > 0.0f) ++bonus_steps;
  }
  // The reference run does reach the goal (it is where the EE went), so the
  // bonuses were part of what was compared.
  EXPECT_GT(bonus_steps, 0);
}

TEST(Hindsight, RelabelledTransitionEqualsEnvWithThatTarget) {
  expect_relabel_matches_env_with_that_target("");
}

TEST(Hindsight, RelabelsTheLearningFeaturesToo) {
  expect_relabel_matches_env_with_that_target(
      "observation: {joint_sincos: true, orientation_error: true}");
}

TEST(Hindsight, RelabelToOwnTargetKeepsTheTransition) {
  Env env(load_scenario("random-joints"));
  std::vector<float> rewards;
  const auto obs = run(env, 5, rewards);
  const GoalRelabeler relabel(load_scenario("random-joints"));
  Pose own;
  own.position = Eigen::Vector3d(1.6, 0, 1.0);
  own.orientation = Eigen::Quaterniond(0.707, 0, 0.707, 0).normalized();
  Eigen::VectorXf o = obs[2];
  Eigen::VectorXf n = obs[3];
  EXPECT_NEAR(relabel.relabel(o.data(), n.data(), rewards[2], own), rewards[2], 1e-5);
  for (int i = 0; i < o.size(); ++i) EXPECT_NEAR(o[i], obs[2][i], 1e-5) << i;
}

TEST(Hindsight, RefusesScenariosWhereTheGoalIsNotInTheObservation) {
  try {
    GoalRelabeler r(with("reach", "noise: {kind: gaussian}"));
    FAIL() << "noise accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("observation noise"), std::string::npos) << e.what();
  }
  EXPECT_THROW(GoalRelabeler(with("reach", "terminate_on: {success: true}")),
               std::invalid_argument);
}

}  // namespace
}  // namespace freefloat::envs
