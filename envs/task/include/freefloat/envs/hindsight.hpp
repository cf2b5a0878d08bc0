// Hindsight goal relabelling (Andrychowicz et al. 2017, "HER") for the
// capture task: a transition recorded while chasing target T is rewritten as
// if the target had been a pose the end-effector actually reached later in
// the same episode. The dynamics do not depend on the target, so the
// rewritten transition is as true as the original; what changes is the
// target part of both observations and the goal terms of the reward.
//
//   GoalRelabeler relabel(scenario);            // throws if it cannot apply
//   const Pose goal = relabel.achieved_goal(next_obs_of_a_later_step);
//   float r = relabel.relabel(obs, next_obs, reward, goal);
//
// The reward is R' = R - goal_reward(original target) + goal_reward(goal)
// (reward.hpp), both evaluated from the observations, so the goal-independent
// terms (self-collision, base contact, obstacle, joint velocity) carry over
// exactly. Requirements, checked by the constructor: no observation noise
// (the observations must hold the true target, d and ϑ), no termination on
// success (it would make termination depend on the goal), static targets
// (the target velocity entries are 0). Allocation-free after construction.
#pragma once

#include "freefloat/envs/physics.hpp"
#include "freefloat/envs/scenario.hpp"

namespace freefloat::envs {

class GoalRelabeler {
 public:
  // Throws std::invalid_argument naming the reason if the scenario cannot be
  // relabelled (see the file comment).
  explicit GoalRelabeler(const ScenarioConfig& scenario);

  int observation_size() const { return observation_size_; }

  // The EE pose an observation records (the goal that state achieved).
  Pose achieved_goal(const float* obs) const;

  // Rewrites the target entries of obs and next_obs (target pose, target -
  // EE, d, ϑ, and the ϑ-vector when present) for `goal` and returns the
  // reward of the step obs -> next_obs under that goal. The change-of-distance
  // term takes the previous d from obs, as the env does (its reset
  // observation holds the reset d, and the first step is guided from it).
  float relabel(float* obs, float* next_obs, float reward, const Pose& goal) const;

 private:
  Pose target_of(const float* obs) const;
  void write_goal(float* obs, const Pose& goal) const;

  RewardConfig reward_;
  int observation_size_ = 0;
  int ee_position_ = 0, ee_quaternion_ = 0;
  int target_position_ = 0, target_quaternion_ = 0;
  int relative_ = 0, d_ = 0, theta_ = 0;
  int theta_vector_ = -1;  // -1: no orientation_error feature
};

}  // namespace freefloat::envs
