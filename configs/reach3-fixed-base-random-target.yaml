# Learning check of the learning core: the 3-DOF fixed-base reach of
# spec §5 `reach3-fixed-base` (dissertation §5.2.1), with the target drawn per
# episode inside the arm's reach (a randomised-target variant). Success: d <
# 0.1 m at the end of the episode (spec §6 with the §5.2.2 d0).
#
# 3-step returns (learner.n_step 3): on the local cluster the best and final
# snapshots reached 99-100 % of 100 fresh episodes in 3 of 3 seeds at 200 000
# env steps, against 90 / 78 % with one-step returns (docs/learning.md, "The
# main job").
#
# Reward: the spec §4 §5.2.2 row (k_d 30, r_d 0.2) scaled by 0.01. Scaling
# every term by one positive factor leaves the optimal policy unchanged; it
# keeps Q values near 1 instead of ~-3000, which DDPG with a 0.001 learning
# rate learns far faster. TD3 (twin critics, actor lr 3e-4): plain DDPG on
# this config peaked at 80 % and then became unstable (docs/learning.md).
# Networks are smaller than spec §6's (400, 300) and tau is 0.005 instead of
# 0.001 so the check fits a CI budget; the spec §6 values stay the defaults
# of every other config.
# Used by tests/training/reach_learning_slowtest.cpp and scripts/demo.sh;
# docs/learning.md records the budget and the measured runtime.
scenario: reach3-fixed-base
scenario_overrides:
  target:
    position_lo: [0.8, -0.5, 0.5]
    position_hi: [1.3, 0.5, 1.3]
  reward:
    k_d: 0.3      # 30 x 0.01
    r_d: 0.002    # 0.2 x 0.01
seed: 1
envs: 8
max_env_steps: 200000
learning_starts: 2000
random_steps: 2000
updates_per_env_step: 1.0
learner:
  hidden: [128, 128]
  tau: 0.005
  algorithm: td3
  actor_lr: 0.0003
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.2
  n_step: 3
evaluation:
  every_env_steps: 25000
  episodes: 20
  seed: 1000
