# configs/reproduce/s6.2.2-random-target-orientation.yaml (with its attitude curriculum) and configs/reproduce/overlays/decision-interval-wide.yaml laid over it, as trained by `freefloat bench learning --case s6.2.2-random-target-orientation --minutes 60 --seeds 1` (the resolved config the run wrote; the file is its best snapshot, policy version 5640)
scenario: random-target-orientation
scenario_overrides:
  reward: {p_j: 0.005, k_d: 1.0, k_theta: 0.01}
  observation: {joint_sincos: true, orientation_error: true}
  training_starts: {toward_target: 0.5}
  training_curriculum: {orientation_from: 0.2, step: 0.1, gate: 0.4, window: 100}
seed: 1
max_env_steps: 0
max_minutes: 60
updates_per_env_step: 0.03125
learning_starts: 5000
report_seconds: 5
envs: 8
env_threads: 1
random_steps: 0
hindsight_goals: 0
learner:
  hidden: [256, 256]
  algorithm: td3
  gamma: 0.98999999999999999
  tau: 0.0050000000000000001
  actor_lr: 0.00029999999999999997
  critic_lr: 0.001
  adam_beta1: 0.90000000000000002
  adam_beta2: 0.999
  adam_epsilon: 1e-08
  grad_clip_norm: 0
  actor_action_l2: 1
  policy_average_tau: 0.0001
  final_layer_init: 0.0030000000000000001
  batch_size: 128
  replay_capacity: 1000000
  prioritized_replay: false
  per_alpha: 0.59999999999999998
  per_beta_start: 0.40000000000000002
  per_beta_updates: 100000
  per_epsilon: 9.9999999999999995e-07
  n_step: 3
  td3_policy_delay: 2
  td3_target_noise: 0.20000000000000001
  td3_noise_clip: 0.5
  noise: gaussian
  noise_sigma: 0.10000000000000001
  ou_theta: 0.14999999999999999
  ou_dt: 1
  action_noise_scale: [0.5, 1, 1, 0.29999999999999999, 1, 1]
  joint_rate_feedback: [0.25, 1, 1, 0.25, 1, 1]
  decision_interval: 4
  normalize_observations: true
  observation_clip: 5
  threads: 1
evaluation:
  every_env_steps: 400000
  episodes: 30
  seed: 1000
checkpoint:
  every_seconds: 60
  replay: false
  keep: 2
