# Overlay for `freefloat reproduce --overlay baseline` (docs/results.md): the
# dissertation's own method (spec §6, docs/model.md §6), laid over every case
# config of configs/reproduce/ (nested mappings merge, anything else
# replaces; common::merge_yaml). Each case keeps its scenario, its variant
# (p_j, noise model, heavy coupling), its seed and its budget; the learner
# becomes:
# - DDPG, actor and critic (400, 300), lr 0.001 both, tau 0.001, gamma 0.99,
#   minibatch 128, replay 50 000, one update per env step, no observation
#   normalisation, 1-step returns, learning from the first minibatch on;
# - exploration: an Ornstein-Uhlenbeck process stepped every control step
#   (dt 0.025 s) with mean attraction 0.15 1/s and sigma 0.3 N·m, i.e. in
#   action units 0.05 for J1-J3 (±6 N·m) and 0.1 for J4-J6 (±3 N·m):
#   noise_sigma 0.1 times action_noise_scale (0.5, 0.5, 0.5, 1, 1, 1);
# - the plain §4 reward of the case (its scenario's coefficients; no shaping,
#   no rate feedback, no training starts, no learning features).
# The dissertation's method trains on the whole scenario: no attitude
# curriculum (a case file's training_curriculum is turned off).
scenario_overrides: {training_curriculum: {orientation_from: 1}}
random_steps: 0
learning_starts: 128
updates_per_env_step: 1
hindsight_goals: 0
learner:
  algorithm: ddpg
  hidden: [400, 300]
  tau: 0.001
  gamma: 0.99
  actor_lr: 0.001
  critic_lr: 0.001
  batch_size: 128
  replay_capacity: 50000
  prioritized_replay: false
  n_step: 1
  normalize_observations: false
  actor_action_l2: 0
  noise: ou
  ou_theta: 0.15
  ou_dt: 0.025
  noise_sigma: 0.1
  action_noise_scale: [0.5, 0.5, 0.5, 1, 1, 1]
