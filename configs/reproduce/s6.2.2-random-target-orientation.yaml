# Reproduction of dissertation §6.2.2 (spec §6 "Results to reproduce or beat").
# Multi-scenario: target position and orientation (roll, pitch, yaw in [0, 30] deg) drawn per episode.
# Scenario `random-target-orientation` of spec §5 (envs/scenarios/random-target-orientation.yaml) with the reward of
# its spec §4 row; variants are overrides, not new scenarios (spec §5).
# Run with `freefloat reproduce --cases s6.2.2-random-target-orientation --budget-minutes M`
# (docs/results.md); the wall-clock budget, not max_env_steps, ends the run.
#
# Learner: TD3 (twin critics, delayed actor) with smaller networks (128, 128) and a
# faster target update than spec §6's DDPG (400, 300), tau 0.001, because the
# budgets here are minutes on 2 cores, not the dissertation's hours; TD3 was
# the variant that learned reliably in the learning check (docs/learning.md).
# Replay 200 000 (spec §6 allows larger than 50 000). gamma 0.99, batch 128,
# critic lr 0.001 as spec §6.
scenario: random-target-orientation
scenario_overrides:
  reward: {p_j: 0.005}      # the velocity term of eq. 6.1, spec §4
  # Training targets' attitudes start at 20 % of their range and widen by 10 %
  # whenever 40 of 100 training episodes at the current range succeed
  # (docs/learning.md "Orientation curriculum"; evaluation always draws the
  # whole range). Measured: 50 % best / 52 % final in 60 minutes against
  # 45 / 44 % without it (docs/results.md).
  training_curriculum: {orientation_from: 0.2, step: 0.1, gate: 0.4, window: 100}
seed: 1
envs: 8
max_env_steps: 6000000   # the dissertation's 15000 episodes x 400 steps
random_steps: 5000
learning_starts: 5000
updates_per_env_step: 0.5
report_seconds: 5
learner:
  algorithm: td3
  hidden: [128, 128]
  tau: 0.005
  actor_lr: 0.0003
  critic_lr: 0.001
  batch_size: 128
  replay_capacity: 200000
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.2
evaluation:
  every_env_steps: 20000
  episodes: 20
  seed: 1000
