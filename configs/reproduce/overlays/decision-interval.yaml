# Overlay for `freefloat reproduce --overlay decision-interval` (docs/results.md,
# "Held decisions"): the learning-aids overlay (see learning-aids.yaml for
# each of its settings and why) with the policy deciding every 4 control
# steps (learner.decision_interval; docs/learning.md "The decision
# interval"), laid over every case config of configs/reproduce/ (nested
# mappings merge, anything else replaces; common::merge_yaml).
# A deviation from spec §6, stated in the results table:
# - Decision interval 4: the network's output plus noise is held for 4
#   control steps (100 ms) while the physics and the rate feedback step
#   every 25 ms; one replay transition per decision (mean reward of its
#   steps), gamma 0.99 and the 3-step returns per decision.
# - 0.03125 updates per env step, i.e. 0.125 per decision: the learner is
#   the bottleneck on two cores, and on §6.2.1 four times the data per
#   update learned where the same updates on less data did not.
# - No env-step cap (max_env_steps 0): the wall-clock budget ends the run;
#   at ~17 000 control steps/s a 30-minute run sees ~75 000 episodes, far
#   beyond the dissertation's 10 000 (reported beside each result).
# - Evaluation every 400 000 env steps on 30 episodes.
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
  hidden: [128, 128]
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
