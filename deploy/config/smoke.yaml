# A short fleet run for checks: scripts/e2e-docker.sh and the topology test
# (tests/deploy/compose_topology_test.cpp) use it, with
# TRAIN_CONFIG=./config/smoke.yaml. Same task as train.yaml (spec §5
# reach3-fixed-base, random targets), tiny networks, a snapshot + evaluation
# every 3000 env steps on 2 episodes, so a snapshot is written and evaluated
# within a minute on a 2-core machine. No env-step budget: the check stops
# the fleet itself; max_minutes stops a forgotten one.
scenario: reach3-fixed-base
scenario_overrides:
  target:
    position_lo: [0.8, -0.5, 0.5]
    position_hi: [1.3, 0.5, 1.3]
seed: 7
envs: 2
max_env_steps: 0
max_minutes: 20
learning_starts: 256
random_steps: 256
updates_per_env_step: 0.25
report_seconds: 1.0
learner:
  hidden: [32, 32]
  batch_size: 64
  algorithm: td3
evaluation:
  every_env_steps: 3000
  episodes: 2
  seed: 1000
