# configs/reproduce/s5.3.1-reach.yaml with configs/reproduce/overlays/learning-aids.yaml laid over it (freefloat reproduce --overlay; docs/results.md)
scenario: reach
seed: 1
envs: 8
max_env_steps: 2000000
random_steps: 0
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
  replay_capacity: 1000000
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.1
  n_step: 3
  actor_action_l2: 1.0
  action_noise_scale: [0.5, 1, 1, 0.3, 1, 1]
  joint_rate_feedback: [0.25, 1, 1, 0.25, 1, 1]
evaluation:
  every_env_steps: 50000
  episodes: 30
  seed: 1000
scenario_overrides:
  observation: {joint_sincos: true, orientation_error: true}
  reward: {k_d: 1.0, k_theta: 0.01}
  training_starts: {toward_target: 0.5}
