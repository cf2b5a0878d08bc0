# Overlay for `freefloat reproduce --overlay learning-aids` (docs/results.md):
# laid over every case config of configs/reproduce/ (nested mappings merge,
# anything else replaces; common::merge_yaml), so each case keeps its own
# scenario, variant (p_j, noise model, heavy coupling) and seed, and gains the
# settings that made the 6-DOF agents learn on this project's budgets
# (configs/random-target-learning.yaml; docs/learning.md, runs K4 and N).
# A deviation from spec §4 and §6, stated in the results table:
# - Reward shaping 10x spec §4's 6-DOF rows: k_d 1 per m, k_theta 0.01 per
#   degree (r_d, r_theta, penalties and the success test as spec). With 0.1
#   and 0.001 no §6.2.1 run learned (runs L, M).
# - Rate feedback in the policy (learner.joint_rate_feedback, action units
#   per rad/s): action = clamp(tanh(net) - g * dq, -1, 1); without it no run
#   learned to hold a target it started on (runs K, K2 vs K3, K4).
# - Training starts (actors only; the evaluator starts as the scenario says):
#   half of the resets put the arm at rest on the joint-space line towards
#   the IK solution of the drawn target.
# - sin/cos(q) and the orientation-error vector appended to the observation.
# - TD3 settings of run N: 3-step returns, exploration sigma 0.1 scaled per
#   joint, no uniform-random warm-up, action L2 1.0, replay 1 000 000, 0.5
#   updates per env step; evaluation of every 50 000 env steps on 30 episodes.
# - Policy averaging (learner.policy_average_tau 1e-4): the acting and
#   published policy is a moving average of the trained actor; on §5.3.1 the
#   final snapshot then scored as the best (100 %) where without it the final
#   one had left the target (docs/results.md, "The pitching wrist").
scenario_overrides:
  observation: {joint_sincos: true, orientation_error: true}
  reward: {k_d: 1.0, k_theta: 0.01}
  training_starts: {toward_target: 0.5}
learning_starts: 5000
random_steps: 0
updates_per_env_step: 0.5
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
evaluation:
  every_env_steps: 50000
  episodes: 30
