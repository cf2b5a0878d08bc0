// Test helper: plays the policies that spin an arm hardest within the torque
// limits and collects what the runaway tests assert on.
#pragma once

#include "freefloat/common/random.hpp"
#include "freefloat/envs/env.hpp"
#include "freefloat/envs/scenario.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>

namespace freefloat::envs::testing_support {

struct RunawayStats {
  int episodes = 0;
  int diverged = 0;
  bool all_finite = true;
  double max_joint_rate = 0.0;        // rad/s, over every step
  double max_linear_momentum = 0.0;   // |P| from rest, kg·m/s
  double max_angular_momentum = 0.0;  // |L| from rest, kg·m²/s
  int max_substeps = 0;
};

// Per policy family, `random_episodes` episodes each of: uniform actions in
// [-1, 1] drawn every step; bang-bang (±1 per joint, new sign every step);
// held bang-bang (±1 per joint, sign held for 20-100 steps); and
// `constant_episodes` of +1 on every joint (the fastest spin-up there is).
inline RunawayStats run_runaway_policies(const ScenarioConfig& scenario, int random_episodes,
                                         int constant_episodes, std::uint64_t seed) {
  Env env(scenario);
  Eigen::VectorXf obs(env.observation_size());
  Eigen::VectorXf action(env.action_size());
  Eigen::VectorXi hold = Eigen::VectorXi::Zero(env.action_size());
  StepInfo info;
  common::Rng rng(seed);
  RunawayStats st;
  const auto episode = [&](int kind) {
    env.reset(rng.next_u64(), obs, info);
    action.setZero();
    hold.setZero();
    while (!info.terminated && !info.truncated) {
      for (int j = 0; j < action.size(); ++j) {
        switch (kind) {
          case 0:
            action[j] = static_cast<float>(rng.uniform(-1, 1));
            break;
          case 1:
            action[j] = rng.uniform(0, 1) < 0.5 ? -1.0f : 1.0f;
            break;
          case 2:
            if (hold[j]-- <= 0) {
              action[j] = rng.uniform(0, 1) < 0.5 ? -1.0f : 1.0f;
              hold[j] = 20 + static_cast<int>(rng.uniform(0, 80));
            }
            break;
          default:
            action[j] = 1.0f;
        }
      }
      env.step(action, obs, info);
      const ArmState& s = env.arm_state();
      st.all_finite = st.all_finite && obs.allFinite() && s.dq.allFinite();
      st.max_joint_rate = std::max(st.max_joint_rate, s.dq.cwiseAbs().maxCoeff());
      st.max_linear_momentum = std::max(st.max_linear_momentum, s.linear_momentum.norm());
      st.max_angular_momentum = std::max(st.max_angular_momentum, s.angular_momentum.norm());
      st.max_substeps = std::max(st.max_substeps, info.physics_substeps);
    }
    ++st.episodes;
    if (info.diverged) ++st.diverged;
  };
  for (int kind = 0; kind < 3; ++kind) {
    for (int e = 0; e < random_episodes; ++e) episode(kind);
  }
  for (int e = 0; e < constant_episodes; ++e) episode(3);
  return st;
}

}  // namespace freefloat::envs::testing_support
