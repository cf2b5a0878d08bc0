# Overlay for `freefloat reproduce --overlay decision-interval-wide` (docs/results.md,
# "Held decisions"): the decision-interval overlay (decision-interval.yaml, where
# each setting and its reason are listed) with actor and critic networks of
# (256, 256) instead of (128, 128). Measured, seed 1, 100 fresh episodes:
# §6.2.1 random targets 66 % best and final in 25 minutes (48 % with (128, 128));
# §6.3.3 with the velocity penalty 82 % best and final in 30 minutes (82 / 78 %).
# Each update costs ~2.5x as much: on two cores the learner runs ~200 updates/s
# instead of ~550, so a run of the same minutes sees fewer env steps.
scenario_overrides:
  observation: {joint_sincos: true, orientation_error: true}
  reward: {k_d: 1.0, k_theta: 0.01}
  training_starts: {toward_target: 0.5}
max_env_steps: 0
learning_starts: 5000
random_steps: 0
updates_per_env_step: 0.03125
learner:
  algorithm: td3
  hidden: [256, 256]   # the one difference from decision-interval.yaml
  tau: 0.005
  actor_lr: 0.0003
  replay_capacity: 1000000
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.1
  n_step: 3
  actor_action_l2: 1.0
  policy_average_tau: 0.0001
  action_noise_scale: [0.5, 1, 1, 0.3, 1, 1]
  joint_rate_feedback: [0.25, 1, 1, 0.25, 1, 1]
  decision_interval: 4
evaluation:
  every_env_steps: 400000
  episodes: 30
