# Learning run of issue 4 ("done means"): spec §5 `random-target`, the
# dissertation's §6.2.1 scenario (6-DOF ffsm6, target position drawn per
# episode), trained by `freefloat train` on the local cluster. The spec §6
# success definition is unchanged (d < 0.15 m and theta < 15 deg at the end of
# the 400-step episode).
#
# What differs from spec §6 and why (docs/operations.md, "Learning on
# §6.2.1", records the budget and the measured curve):
# - TD3 with actor lr 3e-4 and tau 0.005, smaller networks (128, 128) and
#   observation normalisation: the settings that made the issue 3 learning
#   check learn within a CI budget (docs/learning.md); the dissertation needed
#   45 h for 72 % with spec §6's DDPG, far beyond what a 2-core VM shares.
# - Replay 1 000 000 (spec §6 allows larger) and 0.5 updates per env step, so
#   an hour of a shared 2-core VM sees ~1 M env steps.
scenario: random-target
seed: 1
envs: 8
max_env_steps: 2000000
learning_starts: 5000
random_steps: 0          # uniform random torques make ffsm6 diverge inside ODE (issue 2 open bug)
updates_per_env_step: 0.5
report_seconds: 10
learner:
  hidden: [128, 128]
  tau: 0.005
  algorithm: td3
  actor_lr: 0.0003
  replay_capacity: 1000000
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.2
evaluation:
  every_env_steps: 25000
  episodes: 30
  seed: 1000
