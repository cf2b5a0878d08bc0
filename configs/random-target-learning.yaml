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
# - Hindsight relabelling, 4 goals per step (docs/learning.md): every missed
#   episode still teaches how to reach the poses it passed through.
# - Learning features sin/cos(q) and the orientation-error vector appended to
#   the observation (docs/observation.md): bounded inputs for spinning joints
#   and the direction to turn, which the raw quaternions only imply.
# - 3-step returns, exploration sigma 0.1 (spec §6 only says "noise on
#   actions"; 0.2 spins the 0.0063 kg m^2 wrist roll up to tens of rad/s in an
#   episode), no uniform-random warm-up (it spins every joint).
# - Replay 1 000 000 (spec §6 allows larger) and 0.5 updates per env step.
# - Action L2 1.0 on the actor loss (docs/learning.md): without it the same
#   run (session 3, 360 k env steps, 0 % success) saturated every joint's
#   torque and spun the wrist roll to ~1000 rad/s.
#
# Session 5: every session 3-4 run of this config was on a cluster whose
# learner trained on data tens of thousands of updates old (docs/learning.md,
# "The cluster's data lag"); the reasons above were measured there. After the
# fix (the ingest window) it still gives 0 % by ~1 M env steps
# (docs/learning.md, "ffsm6 after the ingest window").
scenario: random-target
scenario_overrides:
  observation: {joint_sincos: true, orientation_error: true}
seed: 1
envs: 8
max_env_steps: 4000000   # the dissertation's 10 000 episodes x 400 steps
learning_starts: 5000
random_steps: 0
hindsight_goals: 4
updates_per_env_step: 0.5
report_seconds: 30
learner:
  hidden: [128, 128]
  tau: 0.005
  algorithm: td3
  actor_lr: 0.0003
  replay_capacity: 1000000
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.1
  n_step: 3
  actor_action_l2: 1.0
evaluation:
  every_env_steps: 50000
  episodes: 30
  seed: 1000
