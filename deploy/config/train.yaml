# Training config of the docker compose fleet (deploy/docker-compose.yml,
# docs/deployment.md), mounted read-only at /config/train.yaml in the learner.
# Keys: docs/configuration.md. Scenario names: spec §5; hyper-parameters not
# given here are spec §6's defaults (Table 4.1).
#
# The fleet trains the 3-DOF fixed-base reach with random targets, the same
# task as configs/reach3-fixed-base-random-target.yaml (the learning check,
# TD3, >= 90 % success in 200k env steps; its comments explain the scaled
# reward). Change `scenario` (and the overrides) for another task of spec §5.
#
# Seeds (the compose knobs for reproducibility): `seed` is the run seed, each
# actor's envs and noise use derive_seed(seed, actor id); `evaluation.seed`
# fixes the evaluator's suite.
scenario: reach3-fixed-base
scenario_overrides:
  target:
    position_lo: [0.8, -0.5, 0.5]
    position_hi: [1.3, 0.5, 1.3]
  reward:
    k_d: 0.3
    r_d: 0.002
seed: 1
envs: 8                # actors override it with --envs (ENVS_PER_ACTOR)
max_env_steps: 400000  # the learner stops itself (final snapshot) at this budget; 0 = run until stopped
learning_starts: 2000
random_steps: 2000
updates_per_env_step: 1.0
learner:
  hidden: [128, 128]
  tau: 0.005
  algorithm: td3
  actor_lr: 0.0003
  normalize_observations: true
  noise: gaussian
  noise_sigma: 0.2
evaluation:
  every_env_steps: 25000
  episodes: 20
  seed: 1000
