# configs/reach3-fixed-base-random-target.yaml as trained by `freefloat bench learning --case configs/reach3-fixed-base-random-target.yaml --minutes 5 --max-env-steps 200000 --seeds 3` (seed 2; the resolved config the run wrote)
scenario: reach3-fixed-base
scenario_overrides:
  target:
    position_lo: [0.8, -0.5, 0.5]
    position_hi: [1.3, 0.5, 1.3]
  reward:
    k_d: 0.3
    r_d: 0.002
seed: 2
max_env_steps: 200000
max_minutes: 5
updates_per_env_step: 1
learning_starts: 2000
report_seconds: 2
envs: 8
env_threads: 1
random_steps: 2000
hindsight_goals: 0
learner:
  hidden: [128, 128]
  algorithm: td3
  gamma: 0.98999999999999999
  tau: 0.0050000000000000001
  actor_lr: 0.00029999999999999997
  critic_lr: 0.001
  adam_beta1: 0.90000000000000002
  adam_beta2: 0.999
  adam_epsilon: 1e-08
  grad_clip_norm: 0
  actor_action_l2: 0
  final_layer_init: 0.0030000000000000001
  batch_size: 128
  replay_capacity: 50000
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
  noise_sigma: 0.20000000000000001
  ou_theta: 0.14999999999999999
  ou_dt: 1
  normalize_observations: true
  observation_clip: 5
  threads: 1
evaluation:
  every_env_steps: 25000
  episodes: 20
  seed: 1000
checkpoint:
  every_seconds: 60
  replay: false
  keep: 2
