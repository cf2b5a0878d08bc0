# Learning check of the learning core (issue 3): the 3-DOF fixed-base reach of
# spec §5 `reach3-fixed-base` (dissertation §5.2.1), with the target drawn per
# episode inside the arm's reach (a randomised-target variant), spec §4 §5.2.2
# reward (k_d 30, d0 0.1 m, r_d 0.2). Success: d < 0.1 m at the episode's end.
# Used by tests/training/reach_learning_slowtest.cpp; docs/learning.md gives
# the budget and the measured runtime.
scenario: reach3-fixed-base
scenario_overrides:
  target:
    position_lo: [0.8, -0.5, 0.5]
    position_hi: [1.3, 0.5, 1.3]
seed: 1
envs: 8
max_env_steps: 60000
learning_starts: 2000
random_steps: 2000
updates_per_env_step: 1.0
learner:
  hidden: [400, 300]        # spec §6
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.2
evaluation:
  every_env_steps: 20000
  episodes: 20
  seed: 1000
